"""Generate (at first use) and import the project's MAVLink dialect, fcs/icd/dialect/hsv.xml.

The Python module is produced by pymavlink's own generator (mavgen, wire protocol 2.0); it is
never hand-edited and never committed. It is written to `fcs/icd/_generated/` when that
directory is writable, else to a per-user cache directory (`$XDG_CACHE_HOME/hsv-hil/dialects`,
default `~/.cache/hsv-hil/dialects`).

Includes: hsv.xml says `<include>common.xml</include>`. The included files are resolved at
generation time first beside hsv.xml (a project-local include), else in the message
definitions that pymavlink ships (`pymavlink/dialects/v20/*.xml`). We do not vendor common.xml
(a public project's file, ~7,000 lines): the generated code and its XML then always come from
the same installed pymavlink, which is what a fresh `pip install -e .` gives.

Cache key: SHA-256 over hsv.xml, every XML it includes (recursively) and the pymavlink version.
The module file is `hsv_<key[:16]>.py`, so a changed XML or pymavlink gets a new file and an
old one is never half-overwritten. Beside it, `hsv_<key[:16]>.<cache tag>.code` holds the module's
compiled code (marshal, headed by the interpreter's bytecode magic number): compiling the 1.8 MB
module costs 0.3-1.3 s, which every process start (and a warm restart) would otherwise pay when
bytecode caching is off (PYTHONDONTWRITEBYTECODE) or __pycache__ is not writable. Generation writes into a private temporary directory on the
same filesystem and publishes with fcs.runtime.process.files.write_atomic (temp file + rename); two processes starting at the same
moment both generate and the second rename replaces an identical, complete file.
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import io
import marshal
import os
import re
import sys
import threading
from pathlib import Path
from types import ModuleType


DIALECT_NAME = "hsv"
DIALECT_XML = Path(__file__).resolve().parent / "dialect" / "hsv.xml"
_PACKAGE_OUT_DIR = Path(__file__).resolve().parent / "_generated"
_MODULE_NAME = "fcs.icd._hsv_dialect"  # name in sys.modules of the imported generated module
_INCLUDE_RE = re.compile(r"<include>\s*([^<\s]+)\s*</include>")
_MODULE_MODE = 0o644  # generated code, as pip installs it: readable by every user of the environment

_lock = threading.Lock()
_loaded: dict[str, ModuleType] = {}


class DialectError(RuntimeError):
    """The dialect XML could not be resolved or generated (message says why)."""


def _pymavlink_defs_dir() -> Path:
    import pymavlink  # here, not at import: MAVLINK20 must be set first (fcs.icd does)
    return Path(pymavlink.__file__).resolve().parent / "dialects" / "v20"


def _pymavlink_version() -> str:
    import pymavlink  # as above
    return str(getattr(pymavlink, "__version__", "unknown"))


def _resolve_include(name: str, including_dir: Path) -> Path:
    """Path of an included XML: beside the including file, else in pymavlink's definitions."""
    local = (including_dir / name).resolve()
    if local.is_file():
        return local
    shipped = (_pymavlink_defs_dir() / name).resolve()
    if shipped.is_file():
        return shipped
    raise DialectError(f"include {name!r}: found neither beside {including_dir} nor in "
                       f"pymavlink's message definitions {_pymavlink_defs_dir()}")


def _include_closure(xml_path: Path) -> list[Path]:
    """All XML files xml_path depends on, itself first, each once, in a stable order."""
    order: list[Path] = []
    todo = [xml_path.resolve()]
    while todo:
        path = todo.pop(0)
        if path in order:
            continue
        order.append(path)
        text = path.read_text(encoding="utf-8")
        todo.extend(_resolve_include(n, path.parent) for n in _INCLUDE_RE.findall(text))
    return order


def dialect_hash(xml_path: Path = DIALECT_XML) -> str:
    """Hex SHA-256 of the dialect XML, all its includes and the pymavlink version."""
    h = hashlib.sha256()
    for path in _include_closure(xml_path):
        data = path.read_bytes()
        h.update(path.name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    h.update(b"pymavlink " + _pymavlink_version().encode())
    return h.hexdigest()


def _user_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hsv-hil" / "dialects"


def _writable_dir(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        import tempfile  # imported where used: off the start-up of every process (a few ms)
        probe = tempfile.NamedTemporaryFile(dir=path, prefix=".probe-", delete=True)
        probe.close()
        return True
    except OSError:
        return False


def output_dir(preferred: Path | None = None) -> Path:
    """Where generated modules go: `preferred` or fcs/icd/_generated/ if writable, else the cache."""
    first = preferred if preferred is not None else _PACKAGE_OUT_DIR
    if _writable_dir(first):
        return first
    cache = _user_cache_dir()
    if _writable_dir(cache):
        return cache
    raise DialectError(f"no writable directory for the generated dialect: tried {first} and {cache}")


def _run_mavgen(xml_path: Path, out_py: Path) -> None:
    """Generate out_py from xml_path with pymavlink's mavgen (Python, wire protocol 2.0)."""
    from pymavlink.generator import mavgen, mavparse  # heavy (the code generator): only when generating

    work = out_py.parent
    # A copy of the dialect XML whose includes point at absolute resolved paths, so mavgen
    # (which resolves includes relative to the including file) finds pymavlink's common.xml.
    text = xml_path.read_text(encoding="utf-8")
    text = _INCLUDE_RE.sub(
        lambda m: f"<include>{_resolve_include(m.group(1), xml_path.parent)}</include>", text)
    xml_copy = work / xml_path.name
    xml_copy.write_text(text, encoding="utf-8")

    opts = mavgen.Opts(str(out_py), wire_protocol=mavparse.PROTOCOL_2_0, language="Python3",
                       validate=True)
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured), contextlib.redirect_stderr(captured):
            ok = mavgen.mavgen(opts, [str(xml_copy)])
    except SystemExit as exc:  # mavgen calls exit() on some XML errors
        raise DialectError(f"mavgen failed on {xml_path} (exit {exc.code}):\n{captured.getvalue()}") from None
    except Exception as exc:
        raise DialectError(f"mavgen failed on {xml_path}: {exc!r}\n{captured.getvalue()}") from exc
    if not ok or not out_py.is_file():
        raise DialectError(f"mavgen failed on {xml_path}:\n{captured.getvalue()}")


def generate_dialect(xml_path: Path = DIALECT_XML, out_dir: Path | None = None) -> Path:
    """Path of the generated module for xml_path, generating it if missing (atomic publish)."""
    if not xml_path.is_file():
        raise DialectError(f"dialect XML not found: {xml_path}")
    out = output_dir(out_dir)
    final = out / f"{xml_path.stem}_{dialect_hash(xml_path)[:16]}.py"
    if final.is_file():
        return final
    import shutil
    import tempfile

    from fcs.runtime.process.files import write_atomic  # imported where used, as tempfile
    work = Path(tempfile.mkdtemp(dir=out, prefix=f".gen-{os.getpid()}-"))
    try:
        tmp_py = work / f"{xml_path.stem}.py"  # mavgen names the dialect after the file stem
        _run_mavgen(xml_path, tmp_py)
        write_atomic(final, tmp_py.read_bytes(), _MODULE_MODE)  # a racing twin writes the same bytes
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return final


def _code_cache_path(module_path: Path) -> Path:
    return module_path.with_name(f"{module_path.stem}.{sys.implementation.cache_tag}.code")


def _compiled(module_path: Path):
    """The generated module's code object: from its code cache when that was written by this
    interpreter's bytecode version, else compiled and cached (atomic publish; best effort)."""
    cache = _code_cache_path(module_path)
    magic = importlib.util.MAGIC_NUMBER
    try:
        blob = cache.read_bytes()
        if blob[:len(magic)] == magic:
            return marshal.loads(blob[len(magic):])
    except (OSError, ValueError, EOFError, TypeError):
        pass  # missing, unreadable or damaged: compile it again
    code = compile(module_path.read_bytes(), str(module_path), "exec", dont_inherit=True)
    from fcs.runtime.process.files import UnsafeFileError, write_atomic
    try:
        write_atomic(cache, magic + marshal.dumps(code), _MODULE_MODE)
    except (OSError, UnsafeFileError):
        pass  # a read-only directory: compile at every start, as before
    return code


def load_dialect(xml_path: Path = DIALECT_XML, out_dir: Path | None = None) -> ModuleType:
    """The generated pymavlink dialect module for xml_path (generated at first use, then cached).

    The module has the usual mavgen API: MAVLink, MAVLINK_MSG_ID_HSV_SENSOR,
    MAVLink_hsv_sensor_message, mavlink_map, ...
    """
    key = str(xml_path.resolve())
    with _lock:
        mod = _loaded.get(key)
        if mod is not None:
            return mod
        path = generate_dialect(xml_path, out_dir)
        name = _MODULE_NAME if xml_path.resolve() == DIALECT_XML else f"{_MODULE_NAME}_{path.stem}"
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise DialectError(f"cannot import generated dialect {path}")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        try:
            exec(_compiled(path), mod.__dict__)
        except Exception as exc:
            sys.modules.pop(name, None)
            raise DialectError(f"generated dialect {path} failed to import: {exc!r}") from exc
        _loaded[key] = mod
        return mod


def register_with_mavutil(name: str = DIALECT_NAME) -> ModuleType:
    """Make `mavutil.mavlink_connection(path, dialect=name)` use the project dialect.

    mavutil imports dialects as `pymavlink.dialects.v20.<name>`; this registers the generated
    module under that name (nothing is written into pymavlink's directory).
    """
    mod = load_dialect()
    import pymavlink.dialects.v20 as v20  # pymavlink's package of dialects: only when registering
    sys.modules[f"pymavlink.dialects.v20.{name}"] = mod
    setattr(v20, name, mod)
    return mod
