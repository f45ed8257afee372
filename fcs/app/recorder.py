"""The flight computer's own time history, preallocated, indexed by sensor step.

One row per control cycle: the raw and filtered demands, the flight-path demand, the estimates
and the DSC surface errors (the internals the plant cannot see), plus the commands sent. The
columns are signals of the law's record (fcs.law.signals.FcsSignals), read by name; `record(k, sig)`
copies one row into a preallocated array (no allocation); `result()` returns the rows recorded. The
in-process closed loop and the `fcs` process use the same recorder on the same node, so their
histories can be compared bit for bit.
"""
from __future__ import annotations

import operator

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
    def __init__(self, n_steps: int) -> None:
        self._row = operator.attrgetter(*FcsSignals.check_names(name for _, name in COLUMNS))
        self.rows = np.full((n_steps, len(COLUMNS)), np.nan)
        self.n_steps = n_steps
        self.n = 0

    def record(self, k: int, sig: FcsSignals) -> None:
        """The signals of the cycle for step k (steps outside the run are ignored)."""
        if 0 <= k < self.n_steps:
            self.rows[k] = self._row(sig)
            if k + 1 > self.n:
                self.n = k + 1

    def result(self) -> dict[str, np.ndarray]:
        return {key: self.rows[: self.n, i].copy() for i, key in enumerate(FCS_KEYS)}
