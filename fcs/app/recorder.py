"""The flight computer's own time history, preallocated, indexed by sensor step.

One row per control cycle: the raw and filtered demands, the flight-path demand, the estimates
and the DSC surface errors (the internals the plant cannot see), plus the commands sent. The
columns are signals of the law's record (fcs.law.signals.FcsSignals), read by name; `record(k, sig)`
copies one row into a preallocated array (no allocation); `result()` returns the rows recorded. The
in-process closed loop and the `fcs` process use the same recorder on the same node, so their
histories can be compared bit for bit.

Cost (the framework's share of a step): the row is packed straight into the array's buffer with one
struct.pack_into of the named signals (0.9 us here; numpy's row assignment from a tuple took 3.8 us).
When the flight computer keeps its signals in one float64 array as well (`fc.signal_array`, index order
of FcsSignals.__slots__), the recorder copies that whole row with one buffer copy (0.2 us) and
`result()` picks the columns.
"""
from __future__ import annotations

import operator
import struct

import numpy as np

from fcs.law.signals import FcsSignals

# history key -> signal name
COLUMNS = (
    ("h_cmd_ft", "h_cmd_ft"), ("V_cmd_fps", "V_cmd_fps"), ("h_filt_ft", "h_d_ft"), ("V_filt_fps", "V_d_fps"),
    ("gamma_d_rad", "gamma_d_rad"), ("gamma_est_rad", "gamma_est_rad"), ("alpha_est_rad", "alpha_est_rad"),
    ("S1", "S1"), ("S2", "S2"), ("S3", "S3"), ("fcs_elevator_rad", "elevator_rad"), ("fcs_throttle", "throttle"),
    ("elevator_applied_rad", "elevator_applied_rad"),   # the actuator position the sample reported
    ("fcs_sample_step", "sample_step"), ("fcs_cycles_elapsed", "cycles_elapsed"),   # the time base
)
FCS_KEYS = tuple(key for key, _ in COLUMNS)


class FcsRecorder:
    def __init__(self, n_steps: int, signal_array: np.ndarray | None = None) -> None:
        names = FcsSignals.check_names(name for _, name in COLUMNS)
        self._row = operator.attrgetter(*names)
        self.n_steps = n_steps
        self.n = 0
        self._full = signal_array is not None
        width = len(signal_array) if self._full else len(COLUMNS)
        self._cols = (tuple(FcsSignals.__slots__.index(n) for n in names) if self._full
                      else tuple(range(len(COLUMNS))))
        self.rows = np.full((n_steps, width), np.nan)
        self._buf = memoryview(self.rows.reshape(-1))
        self._bytes = memoryview(self.rows.reshape(-1)).cast("B")
        self._pack = struct.Struct(f"{len(COLUMNS)}d").pack_into
        self._w = width
        self._src = memoryview(signal_array) if self._full else None

    def record(self, k: int, sig: FcsSignals) -> None:
        """The signals of the cycle for step k (steps outside the run are ignored)."""
        if 0 <= k < self.n_steps:
            if self._full:
                j = k * self._w
                self._buf[j:j + self._w] = self._src
            else:
                self._pack(self._bytes, 8 * k * self._w, *self._row(sig))
            if k + 1 > self.n:
                self.n = k + 1

    def value(self, k: int, key: str) -> float:
        """The recorded value of history key `key` at step k (NaN if step k has no row)."""
        return float(self.rows[k, self._cols[FCS_KEYS.index(key)]])

    def result(self) -> dict[str, np.ndarray]:
        return {key: self.rows[: self.n, self._cols[i]].copy() for i, key in enumerate(FCS_KEYS)}
