"""`hsv kernels`: compile the law's and the plant's kernels ahead (or check that their cache is there).

`make venv` runs it, and it is a prerequisite of `make run`, `make test`, `make bench` and `make timing`,
so no process compiles at start-up. A set whose sources changed since its last compile compiles (about
half a minute for the law, a few seconds for the plant); otherwise it loads from the cache. Caches of
older sources are removed.
"""
from __future__ import annotations

import sys

from fcs.law.kernels.jit import CompileWatch

HELP = "Compile the law's and the plant's numba kernels ahead (make venv does), or load them from the cache."


def add_arguments(p) -> None:
    p.add_argument("--keep-old", action="store_true", help="keep the caches of older sources")


def load_all(log=print) -> dict:
    """Warm up both kernel sets, one progress line each; {set: {seconds, compiled, cache}}."""
    from fcs.law.kernels.kset import LAW
    from sim_bridge.plant.kernels.kset import PLANT
    out = {}
    for kset, what in ((LAW, "the flight law's (the control cycle, the UKF's correction)"),
                       (PLANT, "the plant's (RK4 with the servo, the sensor model)")):
        log(f"kernels: {what}: compiling or loading (a first compile takes up to a minute) ...")
        sys.stdout.flush()
        with CompileWatch() as watch:
            seconds = kset.warm_up()
        compiled = len(watch.compiles) > 0
        out[kset.name] = {"seconds": round(seconds, 2), "compiled": compiled, "cache": str(kset.cache_dir)}
        log(f"kernels: {kset.name}: {'compiled' if compiled else 'loaded from the cache'} in {seconds:.2f} s "
            f"(cache {kset.cache_dir})")
    return out


def main(args) -> int:
    from fcs.law.kernels.kset import LAW
    from sim_bridge.plant.kernels.kset import PLANT
    load_all()
    if not args.keep_old:
        for kset in (LAW, PLANT):
            for p in kset.prune():
                print(f"kernels: removed the cache of older sources {p}")
    bad = LAW.unexpected_signatures() + PLANT.unexpected_signatures()
    for line in bad:
        print(f"kernels: error: {line}", file=sys.stderr)
    return 1 if bad else 0
