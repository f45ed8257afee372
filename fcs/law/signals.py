"""The flight computer's signals of the last cycle: one typed record, read by name, or as one array.

`FlightComputer.step` fills it at the end of every cycle (plain float stores, nothing allocated);
the recorder (fcs.app.recorder), the telemetry (fcs.app.telemetry) and the tools read its fields by
name, checked against `FcsSignals.__slots__` when they are built. Units in the names (paper units).
`SIGNAL_NAMES` is the one index order of the signals as an array (`fc.signal_array`: the compiled
flight computer's kernel writes that array and `SignalView` reads it by name; the reference fills it
from its record when asked).
"""
from __future__ import annotations

import numpy as np


class FcsSignals:
    """Commands, demands, estimates and controller internals of one cycle.

    t_s: mission time of the cycle; h_cmd_ft / V_cmd_fps: raw commands (section VII); h_d_ft / V_d_fps:
    the filtered demands; gamma_d_rad, gamma_d_dot_radps: the flight-path demand (24) and its rate;
    *_est_*: the estimate the controllers used; h_hat_ft / q_hat_radps: the observer's own h^, q^
    (the measurement for the full-state estimator); S1..S3, z2, z3: DSC surfaces (30), (39), (43) and
    filters (38), (42); elevator_rad / throttle: the commands sent; elevator_applied_rad: the position
    the vehicle reported with the sample; safe_mode: 1.0 in safe mode; sample_step: the step of the
    sample the cycle ran on (the cycle's own step when it is on time); cycles_elapsed: cycles since the
    previous one (1; more after missed cycles, which every block caught up).
    """

    __slots__ = ("t_s", "h_cmd_ft", "V_cmd_fps", "h_d_ft", "V_d_fps", "gamma_d_rad", "gamma_d_dot_radps",
                 "gamma_est_rad", "alpha_est_rad", "theta_est_rad", "q_est_radps", "h_est_ft", "V_est_fps",
                 "h_hat_ft", "q_hat_radps", "S1", "S2", "S3", "z2", "z3", "elevator_rad", "throttle",
                 "elevator_applied_rad", "safe_mode", "sample_step", "cycles_elapsed")

    def __init__(self) -> None:
        for name in FcsSignals.__slots__:
            setattr(self, name, 0.0)

    @classmethod
    def check_names(cls, names) -> tuple[str, ...]:
        """`names` as a tuple if every one is a signal, else ValueError naming the first unknown one."""
        names = tuple(names)
        for n in names:
            if n not in cls.__slots__:
                raise ValueError(f"unknown flight-computer signal {n!r}; known: {', '.join(cls.__slots__)}")
        return names

    def fill(self, out: np.ndarray) -> np.ndarray:
        """The record's values into `out` (SIGNAL_NAMES order)."""
        out[:] = [getattr(self, n) for n in SIGNAL_NAMES]
        return out


SIGNAL_NAMES: tuple[str, ...] = FcsSignals.__slots__
SIGNAL_INDEX = {name: i for i, name in enumerate(SIGNAL_NAMES)}


def _reader(i: int):
    return property(lambda self: self._mv[i], lambda self, v: self._mv.__setitem__(i, v))


class SignalView:
    """The signals of an array (SIGNAL_NAMES order), read by name like FcsSignals (a memoryview read
    each, about 60 ns); `check_names` as FcsSignals'."""

    __slots__ = ("_mv", "array")
    check_names = FcsSignals.check_names

    def __init__(self, array: np.ndarray) -> None:
        if array.shape != (len(SIGNAL_NAMES),) or array.dtype != np.float64:
            raise ValueError(f"a signal array is float64 of shape ({len(SIGNAL_NAMES)},)")
        self.array = array
        self._mv = memoryview(array)


for _i, _n in enumerate(SIGNAL_NAMES):
    setattr(SignalView, _n, _reader(_i))
del _i, _n
