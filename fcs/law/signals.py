"""The flight computer's signals of the last cycle: one typed record, read by name.

`FlightComputer.step` fills it at the end of every cycle (plain float stores, nothing allocated);
the recorder (fcs.app.recorder), the telemetry (fcs.app.telemetry) and the tools read its fields by
name, checked against `FcsSignals.__slots__` when they are built. Units in the names (paper units).
"""
from __future__ import annotations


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
