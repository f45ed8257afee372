"""A Dask worker plugin: every worker loads the compiled kernels when it starts (late joiners too), so no
run of a campaign compiles or loads them (fcs.law.kernels, sim_bridge.plant.kernels)."""
from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin


class KernelWarmUp(WorkerPlugin):
    name = "hsv-kernels"

    def setup(self, worker) -> None:
        from fcs.law.kernels.kset import FLIGHT, LAW
        from sim_bridge.plant.kernels.kset import PLANT
        LAW.load_for_process(FLIGHT)
        PLANT.load_for_process()
