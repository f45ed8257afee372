"""The metrics of one campaign run: sim_bridge.tools.metrics.compute_metrics plus a few a campaign needs.

Added here (units deg/s, s):
  elevator_rate_rms_degps       RMS of the elevator command rate d(dE)/dt over t >= elevator_rate_from_s
  elevator_rate_max_abs_degps   its largest |value| over the same interval
  diverged_at_s                 time the run stopped because the plant left the envelope (None if not)
`KNOWN_METRICS` lists every name a criterion may use, with its kind ("number", "bool", "str"); the
campaign test checks that it covers what compute_metrics returns.
"""
from __future__ import annotations

import math

import numpy as np

from sim_bridge.tools.metrics import compute_metrics

CORE_METRICS = {
    "scenario": "str", "mode": "str", "diverged": "bool", "divergence_reason": "str", "duration_s": "number",
    "steps": "int", "plant_preset": "str", "estimator": "str", "sensor_preset": "str",
    "altitude_settling_time_s": "number", "altitude_overshoot_ft": "number", "altitude_max_deviation_ft": "number",
    "altitude_final_error_ft": "number", "speed_settling_time_s": "number", "speed_final_error_fps": "number",
    "speed_step_fps": "number", "speed_settling_drag_bound_s": "number",
    "speed_max_deviation_fps": "number", "elevator_max_abs_deg": "number", "throttle_max": "number",
    "throttle_min": "number", "gamma_est_rmse_deg": "number", "alpha_est_rmse_deg": "number",
    "gamma_est_max_abs_err_deg": "number", "alpha_est_max_abs_err_deg": "number",
}
EXTRA_METRICS = {"elevator_rate_rms_degps": "number", "elevator_rate_max_abs_degps": "number",
                 "diverged_at_s": "number"}
KNOWN_METRICS = {**CORE_METRICS, **EXTRA_METRICS}
DEFAULT_ELEVATOR_RATE_FROM_S = 1.0

# The decimated time history each run returns for the envelope plots: name -> (history key, scale).
HISTORY_CHANNELS = {
    "t_s": ("t_s", 1.0),
    "h_ft": ("h_ft", 1.0),
    "h_d_ft": ("h_filt_ft", 1.0),
    "V_fps": ("V_fps", 1.0),
    "V_d_fps": ("V_filt_fps", 1.0),
    "elevator_deg": ("elevator_rad", 180.0 / math.pi),
}


def _finite(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def extra_metrics(hist: dict, dt_s: float, diverged: bool, elevator_rate_from_s: float) -> dict:
    """The metrics above from a run's history (the same function re-checks a re-flown run)."""
    t = hist["t_s"]
    out = {"elevator_rate_rms_degps": None, "elevator_rate_max_abs_degps": None,
           "diverged_at_s": _finite(t[-1] + dt_s) if diverged and len(t) else None}
    sel = t >= elevator_rate_from_s
    e = hist["elevator_rad"][sel]
    if len(e) >= 2:
        rate = np.degrees(np.diff(e)) / dt_s
        out["elevator_rate_rms_degps"] = _finite(np.sqrt(np.mean(rate ** 2)))
        out["elevator_rate_max_abs_degps"] = _finite(np.max(np.abs(rate)))
    return out


def run_metrics(hist: dict, scenario, mode: str, diverged: bool, reason: str,
                elevator_rate_from_s: float = DEFAULT_ELEVATOR_RATE_FROM_S) -> dict:
    m = compute_metrics(hist, scenario, mode, diverged, reason)
    if len(hist.get("t_s", ())):
        m.update(extra_metrics(hist, scenario.dt_s, diverged, elevator_rate_from_s))
    return m


def decimate_history(hist: dict, every: int) -> dict[str, np.ndarray]:
    """Every `every`-th sample (from t = 0) of the HISTORY_CHANNELS, as float32 (compact storage)."""
    out = {}
    for name, (key, scale) in HISTORY_CHANNELS.items():
        if key in hist:
            x = hist[key][::every]
            out[name] = (x * scale if scale != 1.0 else x).astype(np.float32)
    return out
