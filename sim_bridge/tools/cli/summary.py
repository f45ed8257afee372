"""The one-screen summary of a run printed by `hsv run`."""
from __future__ import annotations


def _fmt(v, unit: str = "", prec: int = 1) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{prec}f}{unit}"
    return f"{v}{unit}"


def format_summary(m: dict, run_dir, extra_lines: list[str] | None = None) -> str:
    lines = [
        f"scenario {m['scenario']}  mode {m['mode']}  plant {m.get('plant_preset')}  "
        f"estimator {m.get('estimator')}  sensors {m.get('sensor_preset')}",
        f"  diverged                 {_fmt(m['diverged'])} {m.get('divergence_reason') or ''}".rstrip(),
        f"  simulated                {_fmt(m.get('duration_s'), ' s')} ({m.get('steps')} steps)",
        f"  altitude settling (40ft) {_fmt(m.get('altitude_settling_time_s'), ' s')}   "
        f"overshoot {_fmt(m.get('altitude_overshoot_ft'), ' ft')}   final error "
        f"{_fmt(m.get('altitude_final_error_ft'), ' ft', 2)}   max deviation {_fmt(m.get('altitude_max_deviation_ft'), ' ft')}",
        f"  speed settling (2 ft/s)  {_fmt(m.get('speed_settling_time_s'), ' s')}   final error "
        f"{_fmt(m.get('speed_final_error_fps'), ' ft/s', 3)}   max deviation {_fmt(m.get('speed_max_deviation_fps'), ' ft/s', 2)}",
        f"  elevator max |dE|        {_fmt(m.get('elevator_max_abs_deg'), ' deg', 2)}   throttle "
        f"{_fmt(m.get('throttle_min'), '', 3)} .. {_fmt(m.get('throttle_max'), '', 3)}",
    ]
    if "gamma_est_rmse_deg" in m:
        lines.append(f"  estimate RMSE (t>=5 s)   gamma {_fmt(m['gamma_est_rmse_deg'], ' deg', 5)}   "
                     f"alpha {_fmt(m['alpha_est_rmse_deg'], ' deg', 3)}")
    lines += extra_lines or []
    lines.append(f"  run folder               {run_dir}")
    return "\n".join(lines)
