"""The plant's time history of a closed-loop run on the controller's time base, preallocated.

Row k holds the plant truth at t_k (the state the k-th sensor sample was taken from) and the
actuator command the plant applied over [t_k, t_k+1]. The flight computer's internals are
recorded by fcs.app.recorder.FcsRecorder on the same step index; `merge_histories` joins the two.
The in-process closed loop and the `sim-bridge` process use the same node and recorder, so their histories
can be compared bit for bit.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fcs.runtime.process.files import load_npz, save_npz

TRUTH_KEYS = ("t_s", "h_ft", "V_fps", "gamma_rad", "alpha_rad", "q_radps", "theta_rad", "beta")
COMMAND_KEYS = ("elevator_rad", "throttle")


class History:
    def __init__(self, n_steps: int) -> None:
        self.arrays = {k: np.full(n_steps, np.nan) for k in TRUTH_KEYS + COMMAND_KEYS}
        self.n = 0
        self._truth = [self.arrays[k] for k in TRUTH_KEYS]
        self._elev = self.arrays["elevator_rad"]
        self._thr = self.arrays["throttle"]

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

    def result(self) -> dict[str, np.ndarray]:
        """The recorded rows only (a run that stopped early is truncated)."""
        return {k: v[: self.n].copy() for k, v in self.arrays.items()}


def merge_histories(plant: dict[str, np.ndarray], fcs: dict[str, np.ndarray] | None) -> dict[str, np.ndarray]:
    """Plant rows and flight-computer rows on the same step index (truncated to the shorter)."""
    if not fcs:
        return dict(plant)
    n = min(len(plant["t_s"]), min(len(v) for v in fcs.values()))
    out = {k: v[:n] for k, v in plant.items()}
    out.update({k: v[:n] for k, v in fcs.items()})
    return out


def save_history(path: str | Path, hist: dict[str, np.ndarray]) -> None:
    """history.npz, written atomically (temp file + rename)."""
    save_npz(path, hist)


def load_history(path: str | Path) -> dict[str, np.ndarray]:
    return load_npz(path)
