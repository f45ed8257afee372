"""The law's kernel set (fcs.law.kernels.jit.KernelSet): which modules hold which kernels, and their warm-up.

Importing a kernel module compiles (or loads from the cache) each of its signatures. A process loads
the kernels it flies with, `modules_for(cfg)`, at its start, before its loop (fcs, campaign workers; a
compiled flight computer built without it does it itself, at construction); `hsv kernels` compiles
them all ahead, the benchmark's too.
"""
from __future__ import annotations

from pathlib import Path

from fcs.law.kernels.jit import KernelSet

CYCLE = ("fcs.law.kernels.cycle",)          # the control cycle (every configuration)
UKF = ("fcs.law.kernels.ukf_correct",)      # the UKF's 50 Hz correction (filterpy's predict and update)
BENCH = ("fcs.law.kernels.parts",)          # single blocks as entry points, for `hsv bench`
FLIGHT = CYCLE + UKF                        # what any configuration may fly (a campaign's workers)
# fcs/law/signals.py: its signal order is compiled into the cycle (layout.SIGNALS)
LAW = KernelSet("law", Path(__file__).parent, CYCLE + UKF + BENCH,
                extra_sources=(Path(__file__).parent.parent / "signals.py",))
warm_up = LAW.warm_up


def modules_for(cfg) -> tuple[str, ...]:
    """The kernel modules a flight computer of configuration `cfg` (FcsConfig) calls."""
    return CYCLE + (UKF if cfg.estimator == "ukf" else ())
