"""The paper figures' fingerprints, per numeric platform, and the command that takes them.

A fingerprint is the SHA-256 of a 60 s in-process history (the listed keys, float64 bytes). It is exact,
so it is a property of the numbers the machine's libraries give: numpy's SIMD kernels (its exp, sin, cos
with AVX-512 differ from those without), OpenBLAS's kernel for the host CPU, libm. The same code on
another CPU may round differently in the last bit (the reference path's fig2-fig7 did between the host
of 0634e66 and the AVX2 EPYC of 2026-12-21), so each platform has its own set, keyed by `signature()`.

    .venv/bin/python tests/support/paper_fingerprints.py        # take this platform's (both kernels)

Run it only on a tree whose paper figures are known to be right (the agreement tests against the
other kernel mode and the README's figure checks pass): it records, it does not judge.
"""
from __future__ import annotations

import ctypes
import glob
import hashlib
import json
import os
import platform
import sys
from pathlib import Path

FILE = Path(__file__).resolve().parents[1] / "sim_bridge" / "tools" / "paper_fingerprints.json"
FIGURES = ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7")


def _openblas_core() -> str:
    import numpy as np
    for lib in glob.glob(os.path.join(os.path.dirname(np.__file__) + ".libs", "*openblas*")):
        so = ctypes.CDLL(lib)
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            fn = getattr(so, name, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                return fn().decode()
    return "unknown"


def signature() -> str:
    """This machine's numeric platform: CPU architecture, numpy version and the SIMD level its kernels
    dispatch to, OpenBLAS's kernel, the C library. E.g. 'x86_64 numpy-2.4.6 X86_V3 openblas-Haswell glibc-2.36'."""
    import numpy as np
    from numpy._core._multiarray_umath import __cpu_features__ as feats
    levels = ("AVX512_SPR", "AVX512_ICL", "AVX512_SKX", "X86_V4", "X86_V3", "X86_V2", "ASIMD", "NEON")
    simd = next((lv for lv in levels if feats.get(lv)), "baseline")
    libc = "-".join(platform.libc_ver()) or "libc-unknown"
    return f"{os.uname().machine} numpy-{np.__version__} {simd} openblas-{_openblas_core()} {libc}"


def load() -> dict:
    return json.loads(FILE.read_text())


def fingerprint(hist: dict, keys) -> str:
    import numpy as np
    m = hashlib.sha256()
    for k in keys:
        m.update(k.encode())
        m.update(np.ascontiguousarray(hist[k], dtype=np.float64).tobytes())
    return m.hexdigest()


def take() -> dict:
    """Fly fig2-fig7 with both kernel modes and record their fingerprints under this signature."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from kernel_modes import with_kernels
    from sim_bridge.tools.inprocess_loop import run_inprocess
    ref, sig = load(), signature()
    for kernels in ("reference", "compiled"):
        got = {}
        for name in FIGURES:
            got[name] = fingerprint(run_inprocess(with_kernels(name, kernels)).history, ref["keys"])
            print(f"{kernels:9s} {name}: {got[name]}")
        ref[kernels][sig] = got
    FILE.write_text(json.dumps(ref, indent=1, sort_keys=True) + "\n")
    print(f"written under {sig!r}: {FILE}")
    return ref


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    take()
