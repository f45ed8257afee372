"""The plant's time history of a closed-loop run on the controller's time base, preallocated.

Row k holds the plant truth at t_k (the state the k-th sensor sample was taken from) and the
actuator command the plant applied over [t_k, t_k+1]. The flight computer's internals are
recorded by fcs.app.recorder.FcsRecorder on the same step index; `merge_histories` joins the two.
The in-process closed loop and the `sim-bridge` process use the same node and recorder, so their histories
can be compared bit for bit.
"""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from fcs.runtime.process.files import load_npz, save_npz

TRUTH_KEYS = ("t_s", "h_ft", "V_fps", "gamma_rad", "alpha_rad", "q_radps", "theta_rad", "beta")
COMMAND_KEYS = ("elevator_rad", "throttle")


class History:
    """Rows of (TRUTH_KEYS, COMMAND_KEYS) in one preallocated float64 array, each part packed straight
    into its buffer by one struct.pack_into (about 0.4 us a row; eight numpy scalar stores took 1.2)."""

    def __init__(self, n_steps: int) -> None:
        self._w = len(TRUTH_KEYS) + len(COMMAND_KEYS)
        self.rows = np.full((n_steps, self._w), np.nan)
        self._bytes = memoryview(self.rows.reshape(-1)).cast("B")
        self._row_bytes = 8 * self._w
        self._truth = struct.Struct(f"{len(TRUTH_KEYS)}d").pack_into
        self._cmd = struct.Struct(f"{len(COMMAND_KEYS)}d").pack_into
        self._cmd_at = 8 * len(TRUTH_KEYS)
        self.n = 0

    def record_truth(self, k: int, t_s: float, x: list) -> None:
        """x: plant state list (V, h, gamma, alpha, q, beta, beta_dot)."""
        self._truth(self._bytes, k * self._row_bytes, t_s, x[1], x[0], x[2], x[3], x[4], x[2] + x[3], x[5])
        if k + 1 > self.n:
            self.n = k + 1

    def record_command(self, k: int, elevator_rad: float, throttle: float) -> None:
        self._cmd(self._bytes, k * self._row_bytes + self._cmd_at, elevator_rad, throttle)

    def result(self) -> dict[str, np.ndarray]:
        """The recorded rows only (a run that stopped early is truncated)."""
        return {k: self.rows[: self.n, i].copy() for i, k in enumerate(TRUTH_KEYS + COMMAND_KEYS)}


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
