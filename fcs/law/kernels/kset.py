"""The law's kernel set (fcs.law.kernels.jit.KernelSet): `LAW.warm_up()` compiles or loads every kernel.

Call it at a process's start, before its loop (fcs, campaign workers, `hsv kernels`); a compiled flight
computer built without it does it itself, at construction.
"""
from __future__ import annotations

from pathlib import Path

from fcs.law.kernels.jit import KernelSet

LAW = KernelSet("law", Path(__file__).parent, ("fcs.law.kernels.cycle", "fcs.law.kernels.ukf_model",
                                                  "fcs.law.kernels.parts"))
warm_up = LAW.warm_up
