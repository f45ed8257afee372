"""How the project compiles its kernels: numba nopython, cached on disk by the content of the sources.

`KernelSet(package_dir)` is one package's kernels (the law's, fcs/law/kernels; the plant's,
sim_bridge/plant/kernels). Its decorators:
  - `set.kernel(signatures)`: an entry point called from Python, with its signatures given (numba
    compiles them, or loads them from the cache, when the module is imported: never at a call) and
    recorded, so `unexpected_signatures()` can tell when a call brought a new type (a recompile);
  - `set.helper`: a function only kernels call (compiled into its callers).
Both are nopython, no fastmath (no reassociation, no FMA contraction: the same operations in the same
order give the same bits as the Python reference), error_model "numpy" (a division by zero gives
inf / nan like numpy instead of raising inside a control cycle).

The cache. numba keys a cached function on its own file only: an edited helper in another file would
leave its callers' cached machine code stale. So every set caches under a folder named by the SHA-256
of all the package's .py files and of the files outside it its kernels compile in (`extra_sources`:
the law's signal order): any edit gives a fresh folder, and `prune()` removes the others. The folder is in the package's __pycache__ (the worktree's own), or under ~/.cache/hsv-hil if
that is not writable; NUMBA_CACHE_DIR, if set, is used as the root instead.
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib
import os
import shutil
import sys
import time
from pathlib import Path

import numba
import numpy.ma  # noqa: F401 -- numba's typeof(ndarray) tests for np.ma.MaskedArray at a kernel's first call;
from numba.core import event  # numpy 2 imports numpy.ma lazily (12-35 ms: a real-time cycle's first law step)

JIT_OPTIONS = {"fastmath": False, "error_model": "numpy"}   # njit: nopython


def source_digest(package_dir: Path, extra: tuple = ()) -> str:
    """SHA-256 (hex, first 16) of every .py file under package_dir and of the `extra` files (sources
    outside the package that its kernels compile in), names and contents."""
    h = hashlib.sha256()
    files = sorted(p for p in package_dir.rglob("*.py") if "__pycache__" not in p.parts)
    for p in files + [Path(e) for e in extra]:
        name = p.relative_to(package_dir).as_posix() if p.is_relative_to(package_dir) else p.name
        h.update(name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def cache_root(package_dir: Path) -> Path:
    """Where a set's digest folders live (see the module docstring)."""
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user) / "hsv-hil" / package_dir.name
    in_tree = package_dir / "__pycache__" / "numba"
    if _writable(in_tree):
        return in_tree
    return Path.home() / ".cache" / "hsv-hil" / "numba" / package_dir.parent.name


@contextlib.contextmanager
def _no_blas_probe():
    """numba probes for a BLAS once, at its first compile or cache load in a process, by importing
    scipy.linalg (0.3-0.4 s of a process's start); the kernels use no BLAS. Unless scipy.linalg is
    loaded anyway (the UKF's filterpy), the probe is told there is none (numba.np.arraymath._HAVE_BLAS,
    which only selects np.vdot's implementation)."""
    if "scipy.linalg" in sys.modules or "numba.np.arraymath" in sys.modules:
        yield
        return
    import numba.np.linalg as nplinalg
    real = nplinalg.ensure_blas

    def no_blas():
        raise ImportError("the project's kernels use no BLAS")
    nplinalg.ensure_blas = no_blas
    try:
        yield
    finally:
        nplinalg.ensure_blas = real


class KernelSet:
    """The compiled kernels of one package; see the module docstring."""

    def __init__(self, name: str, package_dir: Path, modules: tuple[str, ...], extra_sources: tuple = ()) -> None:
        self.name = name
        self.modules = modules      # the kernel modules (importing them compiles or loads their kernels)
        self.loaded_s: float | None = None
        self.load_line: str | None = None
        self._loaded: set[str] = set()
        self.package_dir = Path(package_dir)
        self.digest = source_digest(self.package_dir, tuple(extra_sources))
        self.root = cache_root(self.package_dir)
        self.cache_dir = self.root / self.digest
        self.kernels: dict[str, tuple[object, int]] = {}   # name -> (dispatcher, signatures declared)
        self.helper = numba.njit(**JIT_OPTIONS)

    def kernel(self, signatures):
        """Decorator: an entry point compiled (or loaded from the cache) for `signatures` at import."""
        sigs = list(signatures) if isinstance(signatures, (list, tuple)) else [signatures]

        def decorate(fn):
            old = numba.config.CACHE_DIR
            numba.config.CACHE_DIR = str(self.cache_dir)   # read when the dispatcher's cache is made
            try:
                with _no_blas_probe():
                    disp = numba.njit(sigs, cache=True, **JIT_OPTIONS)(fn)
            finally:
                numba.config.CACHE_DIR = old
            self.kernels[f"{fn.__module__}.{fn.__name__}"] = (disp, len(sigs))
            return disp
        return decorate

    def warm_up(self, modules: tuple[str, ...] | None = None) -> float:
        """Compile or load the kernels of `modules` (default: all of the set's) by importing them; the
        seconds it took (0.0 if they were loaded before)."""
        todo = [m for m in (self.modules if modules is None else modules) if m not in self._loaded]
        if not todo:
            return 0.0
        t0 = time.perf_counter()
        for name in todo:
            importlib.import_module(name)
            self._loaded.add(name)
        dt = time.perf_counter() - t0
        self.loaded_s = (self.loaded_s or 0.0) + dt
        return dt

    def load_for_process(self, modules: tuple[str, ...] | None = None) -> str:
        """warm_up(modules) at a process's start, before its loop; the one log line that says how long it
        took (the same line again once loaded)."""
        if self.load_line is None:
            with CompileWatch() as watch:
                seconds = self.warm_up(modules)
            how = ("compiled: no cache of these sources (`make kernels` compiles ahead)" if watch.compiles
                   else "loaded from the cache")
            self.load_line = f"kernels: the {self.name}'s {how} in {seconds:.2f} s, before the loop (sources {self.digest})"
        return self.load_line

    def unexpected_signatures(self) -> list[str]:
        """Kernels that have more signatures than declared: a call brought a new type and numba compiled."""
        return [f"{name}: {len(d.signatures)} signatures, {n} declared"
                for name, (d, n) in self.kernels.items() if len(d.signatures) != n]

    def prune(self) -> list[Path]:
        """Remove the cache folders of other digests (older sources); returns what was removed."""
        gone = []
        if self.root.is_dir():
            for p in self.root.iterdir():
                if p.is_dir() and p.name != self.digest:
                    shutil.rmtree(p, ignore_errors=True)
                    gone.append(p)
        return gone


class CompileWatch(event.Listener):
    """Counts numba compilations while installed (`with CompileWatch() as w: ...; w.compiles`). A cache
    load is not a compilation; a new signature, a changed type or a stale cache is."""

    def __init__(self) -> None:
        self.compiles: list[str] = []

    def on_start(self, ev) -> None:
        disp = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
        self.compiles.append(getattr(getattr(disp, "py_func", None), "__qualname__", repr(disp)))

    def on_end(self, ev) -> None:
        pass

    def __enter__(self) -> "CompileWatch":
        event.register("numba:compile", self)
        return self

    def __exit__(self, *exc) -> None:
        event.unregister("numba:compile", self)

