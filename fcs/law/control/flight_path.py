"""Flight-path angle demand of eq (24), the altitude loop behind the command filter.

gamma_d = asin(-k_hf (h - h_d) / V). There is no altitude-rate feed-forward in (24) (ERRATA E8):
it is a proportional altitude loop. Its time derivative, needed by the DSC as y_r_dot in (35),
is taken analytically with hdot = V sin(gamma) and the filter's exact h_d_dot; the V_dot/V term
(about 1e-7 of the others at Mach 15) is neglected.
"""
from __future__ import annotations

import math


def flight_path_demand(h_ft: float, h_d_ft: float, V_fps: float, gamma_rad: float,
                       h_d_dot_fps: float, k_hf_per_s: float) -> tuple[float, float]:
    """(gamma_d [rad], gamma_d_dot [rad/s]) of eq (24); the asin argument is clamped to +-0.999."""
    arg = -k_hf_per_s * (h_ft - h_d_ft) / V_fps
    if arg > 0.999:
        arg = 0.999
    elif arg < -0.999:
        arg = -0.999
    arg_dot = -k_hf_per_s * (V_fps * math.sin(gamma_rad) - h_d_dot_fps) / V_fps
    return math.asin(arg), arg_dot / math.sqrt(1.0 - arg * arg)


def flight_path_demand_feedforward(h_ft: float, h_d_ft: float, V_fps: float, gamma_rad: float,
                                   h_d_dot_fps: float, h_d_ddot_fps2: float, k_hf_per_s: float) -> tuple[float, float]:
    """(gamma_d [rad], gamma_d_dot [rad/s]) of eq (24) with the filtered demand's rate fed forward:

        gamma_d = asin((h_d' - k_hf (h - h_d)) / V),
        gamma_d' = (h_d'' - k_hf (V sin(gamma) - h_d')) / V / sqrt(1 - arg^2)   (V'/V neglected, as above).

    With h tracking h_d exactly, gamma_d is the flight path of the demand itself, so the altitude
    follows the command filter instead of lagging it by h_d' / k_hf (about 930 ft for fig2)."""
    arg = (h_d_dot_fps - k_hf_per_s * (h_ft - h_d_ft)) / V_fps
    if arg > 0.999:
        arg = 0.999
    elif arg < -0.999:
        arg = -0.999
    arg_dot = (h_d_ddot_fps2 - k_hf_per_s * (V_fps * math.sin(gamma_rad) - h_d_dot_fps)) / V_fps
    return math.asin(arg), arg_dot / math.sqrt(1.0 - arg * arg)
