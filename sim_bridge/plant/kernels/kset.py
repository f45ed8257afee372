"""The plant's kernel set (fcs.law.kernels.jit.KernelSet, the project's one way to compile):
`PLANT.warm_up()` compiles or loads every kernel. Call it at a process's start, before its loop
(sim-bridge, campaign workers, `hsv kernels`); a compiled plant built without it does it itself.
"""
from __future__ import annotations

from pathlib import Path

from fcs.law.kernels.jit import KernelSet

PLANT = KernelSet("plant", Path(__file__).parent, ("sim_bridge.plant.kernels.rk4", "sim_bridge.plant.kernels.sensor"))
warm_up = PLANT.warm_up
