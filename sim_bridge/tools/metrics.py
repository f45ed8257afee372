"""Closed-loop metrics of a run (units ft, ft/s, deg, s), as written to metrics.json.

Settling time: the first time after which the signal stays within the band (altitude 40 ft,
speed 2 ft/s) of the final raw command until the end of the run; None if it never settles.
Deviation: for a scenario without an altitude step, the largest |h - h0|; with one, the largest lag
|h - h_d| behind the filtered demand (ERRATA E8). The same for speed. Estimate errors are truth minus
estimate over t >= 5 s.

A slow-down is bounded by the airframe: with the throttle at its lowest only drag decelerates the
vehicle. `speed_settling_drag_bound_s` (slow-downs only) is the first speed step's time plus
|dV| / idle deceleration, the latter at the run's own trim (its plant, its initial speed and altitude,
sim_bridge.plant.trim.idle_deceleration_fps2) with the throttle at the actuator's minimum (0 unless the
scenario limits it higher): the earliest a slow-down can settle, from t = 0 like the settling time.
"""
from __future__ import annotations

import math

import numpy as np

from sim_bridge.plant.trim import idle_deceleration_fps2

ALTITUDE_BAND_FT = 40.0
SPEED_BAND_FPS = 2.0
ESTIMATE_FROM_S = 5.0


def settling_time(t: np.ndarray, y: np.ndarray, target: float, band: float) -> float | None:
    """First t after which |y - target| <= band to the end; None if the last sample is outside."""
    outside = np.nonzero(np.abs(y - target) > band)[0]
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    if last == len(t) - 1:
        return None
    return float(t[last + 1])


def _f(x) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def speed_drag_bound_s(scenario) -> float | None:
    """The drag-limited settling bound of a slow-down [s] (module docstring); None for a speed-up or no step."""
    sched = scenario.schedule
    dV = sched.final_V_cmd_fps() - sched.V0_fps
    if not dV < 0:
        return None
    x0 = scenario.initial_state()
    throttle = max(0.0, scenario.actuators.throttle_min or 0.0)
    decel = idle_deceleration_fps2(scenario.plant, float(x0[0]), float(x0[1]), throttle)
    if not decel > 0:
        return None      # a vehicle that cannot slow down at all has no bound
    return _f(min(t for t, _ in sched.speed_steps) + abs(dV) / decel)


def compute_metrics(hist: dict[str, np.ndarray], scenario, mode: str, diverged: bool,
                    divergence_reason: str = "") -> dict:
    sched = scenario.schedule
    t = hist["t_s"]
    h, V = hist["h_ft"], hist["V_fps"]
    h_final, V_final = sched.final_h_cmd_ft(), sched.final_V_cmd_fps()
    dh_step = h_final - sched.h0_ft
    dV_step = V_final - sched.V0_fps
    m: dict = {
        "scenario": scenario.name,
        "mode": mode,
        "diverged": bool(diverged),
        "divergence_reason": divergence_reason,
        "duration_s": _f(t[-1] + scenario.dt_s) if len(t) else 0.0,
        "steps": int(len(t)),
        "plant_preset": scenario.plant_preset,
        "estimator": scenario.fcs.estimator,
        "sensor_preset": scenario.sensor_preset,
    }
    if len(t) == 0:
        return m
    m["altitude_settling_time_s"] = None if diverged else settling_time(t, h, h_final, ALTITUDE_BAND_FT)
    if dh_step != 0:
        m["altitude_overshoot_ft"] = _f(max(0.0, float(np.max((h - h_final) * math.copysign(1, dh_step)))))
        m["altitude_max_deviation_ft"] = _f(np.nanmax(np.abs(h - hist["h_filt_ft"]))) if "h_filt_ft" in hist else None
    else:
        m["altitude_overshoot_ft"] = None
        m["altitude_max_deviation_ft"] = _f(np.max(np.abs(h - sched.h0_ft)))
    m["altitude_final_error_ft"] = _f(h[-1] - h_final)
    m["speed_settling_time_s"] = None if diverged else settling_time(t, V, V_final, SPEED_BAND_FPS)
    m["speed_final_error_fps"] = _f(V[-1] - V_final)
    m["speed_step_fps"] = _f(dV_step)
    m["speed_settling_drag_bound_s"] = speed_drag_bound_s(scenario)
    if dV_step != 0:
        m["speed_max_deviation_fps"] = _f(np.nanmax(np.abs(V - hist["V_filt_fps"]))) if "V_filt_fps" in hist else None
    else:
        m["speed_max_deviation_fps"] = _f(np.max(np.abs(V - sched.V0_fps)))
    m["elevator_max_abs_deg"] = _f(np.degrees(np.nanmax(np.abs(hist["elevator_rad"]))))
    m["throttle_max"] = _f(np.nanmax(hist["throttle"]))
    m["throttle_min"] = _f(np.nanmin(hist["throttle"]))
    if scenario.uses_observer and "gamma_est_rad" in hist:
        # real time: a tick the flight computer did not run has no estimate (NaN row): left out
        sel = (t >= ESTIMATE_FROM_S) & np.isfinite(hist["gamma_est_rad"]) & np.isfinite(hist["alpha_est_rad"])
        if np.any(sel):
            eg = hist["gamma_rad"][sel] - hist["gamma_est_rad"][sel]
            ea = hist["alpha_rad"][sel] - hist["alpha_est_rad"][sel]
            m["gamma_est_rmse_deg"] = _f(np.degrees(np.sqrt(np.mean(eg ** 2))))
            m["alpha_est_rmse_deg"] = _f(np.degrees(np.sqrt(np.mean(ea ** 2))))
            m["gamma_est_max_abs_err_deg"] = _f(np.degrees(np.max(np.abs(eg))))
            m["alpha_est_max_abs_err_deg"] = _f(np.degrees(np.max(np.abs(ea))))
    return m
