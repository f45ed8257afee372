"""Time histories of a closed-loop run on the controller's time base, preallocated.

Row k holds the plant truth at t_k (the state the k-th sensor sample was taken from), the
flight computer's commands and estimates computed at step k, and the filtered demands.
The same recorder serves the in-process runner and the lockstep plant process (which records
the command it received for step k), so their histories can be compared bit for bit.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

TRUTH_KEYS = ("t_s", "h_ft", "V_fps", "gamma_rad", "alpha_rad", "q_radps", "theta_rad", "beta")
COMMAND_KEYS = ("elevator_rad", "throttle")
FCS_KEYS = ("h_cmd_ft", "V_cmd_fps", "h_filt_ft", "V_filt_fps", "gamma_d_rad",
            "gamma_est_rad", "alpha_est_rad", "S1", "S2", "S3")


class History:
    def __init__(self, n_steps: int, with_fcs: bool = True) -> None:
        keys = TRUTH_KEYS + COMMAND_KEYS + (FCS_KEYS if with_fcs else ())
        self.arrays = {k: np.full(n_steps, np.nan) for k in keys}
        self.n = 0
        self._truth = [self.arrays[k] for k in TRUTH_KEYS]
        self._elev = self.arrays["elevator_rad"]
        self._thr = self.arrays["throttle"]
        self._fcs = [self.arrays[k] for k in FCS_KEYS] if with_fcs else None

    def record_truth(self, k: int, t_s: float, x: list) -> None:
        """x: plant state list (V, h, gamma, alpha, q, beta, beta_dot)."""
        a = self._truth
        a[0][k] = t_s
        a[1][k] = x[1]
        a[2][k] = x[0]
        a[3][k] = x[2]
        a[4][k] = x[3]
        a[5][k] = x[4]
        a[6][k] = x[2] + x[3]
        a[7][k] = x[5]
        if k + 1 > self.n:
            self.n = k + 1

    def record_command(self, k: int, elevator_rad: float, throttle: float) -> None:
        self._elev[k] = elevator_rad
        self._thr[k] = throttle

    def record_fcs(self, k: int, fc) -> None:
        """Internals of an fcs.flight_computer.FlightComputer after its step k."""
        a = self._fcs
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

    def result(self) -> dict[str, np.ndarray]:
        """The recorded rows only (a run that stopped early is truncated)."""
        return {k: v[: self.n].copy() for k, v in self.arrays.items()}


def save_history(path: str | Path, hist: dict[str, np.ndarray]) -> None:
    """history.npz, written atomically (temp file + rename)."""
    path = Path(path)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **hist)
    tmp.replace(path)


def load_history(path: str | Path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}
