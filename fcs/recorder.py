"""The flight computer's own time history, preallocated, indexed by sensor step.

One row per control cycle: the raw and filtered demands, the flight-path demand, the estimates
and the DSC surface errors (the internals the plant cannot see), plus the commands sent.
`record(k, fc)` writes floats into preallocated arrays (no allocation); `result()` returns the
rows recorded. The in-process runner and the `fcs` process use the same recorder, so their
histories can be compared bit for bit.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

FCS_KEYS = ("h_cmd_ft", "V_cmd_fps", "h_filt_ft", "V_filt_fps", "gamma_d_rad",
            "gamma_est_rad", "alpha_est_rad", "S1", "S2", "S3", "fcs_elevator_rad", "fcs_throttle",
            "elevator_applied_rad")   # the last: the actuator position the sample reported


class FcsRecorder:
    def __init__(self, n_steps: int) -> None:
        self.arrays = {k: np.full(n_steps, np.nan) for k in FCS_KEYS}
        self._a = tuple(self.arrays[k] for k in FCS_KEYS)
        self.n_steps = n_steps
        self.n = 0

    def record(self, k: int, fc) -> None:
        """Internals of an fcs.flight_computer.FlightComputer after its cycle for step k."""
        if not 0 <= k < self.n_steps:
            return
        a = self._a
        a[0][k] = fc.h_cmd_ft
        a[1][k] = fc.V_cmd_fps
        a[2][k] = fc.h_d_ft
        a[3][k] = fc.V_d_fps
        a[4][k] = fc.gamma_d_rad
        a[5][k] = fc.est.gamma_rad
        a[6][k] = fc.est.alpha_rad
        a[7][k] = fc.dsc.S1
        a[8][k] = fc.dsc.S2
        a[9][k] = fc.dsc.S3
        a[10][k] = fc.cmd.elevator_rad
        a[11][k] = fc.cmd.throttle
        a[12][k] = fc.elevator_applied_rad
        if k + 1 > self.n:
            self.n = k + 1

    def result(self) -> dict[str, np.ndarray]:
        return {k: v[: self.n].copy() for k, v in self.arrays.items()}


def save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """Write arrays to an .npz atomically (temp file + rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
