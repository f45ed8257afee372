"""The table (markdown) and PNG plots of `hsv compare-observers`.

Table columns (units in the header): estimate errors over t >= 5 s, closed-loop altitude and speed
metrics (sim_bridge.tools.metrics), divergence, and the estimator's own compute time per loop step
(output + advance) and per UKF correction, median / p99 in microseconds (wall clock of this
machine: compare rows with each other, not with a budget on another machine).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sim_bridge.tools.plots import finish_figure  # noqa: E402

COLUMNS = (
    ("scenario", "scenario", None),
    ("plant_preset", "plant", None),
    ("row", "estimator", None),
    ("sensor_suite", "suite", None),
    ("diverged", "diverged", None),
    ("gamma_rmse_deg", "gamma RMSE [deg]", 5),
    ("gamma_max_err_deg", "gamma max err [deg]", 5),
    ("alpha_rmse_deg", "alpha RMSE [deg]", 3),
    ("alpha_max_err_deg", "alpha max err [deg]", 3),
    ("altitude_settling_time_s", "h settling [s]", 1),
    ("altitude_max_deviation_ft", "h max dev [ft]", 1),
    ("altitude_final_error_ft", "h final err [ft]", 1),
    ("speed_settling_time_s", "V settling [s]", 1),
    ("speed_max_deviation_fps", "V max dev [ft/s]", 2),
    ("speed_final_error_fps", "V final err [ft/s]", 2),
    ("elevator_max_abs_deg", "max abs dE [deg]", 1),
    ("estimator_loop", "est. step med/p99 [us]", None),
    ("estimator_correct", "UKF correct med/p99 [us]", None),
    ("ukf_nees_gamma_alpha_mean", "NEES(gamma,alpha)", 1),
)


def _cell(m: dict, key: str, prec) -> str:
    v = m.get(key)
    if key == "diverged":
        if not v:
            return "no"
        return f"YES at {m.get('diverged_at_s')} s ({m.get('divergence_reason')})"
    if key in ("estimator_loop", "estimator_correct"):
        if not v or v.get("median_us") is None:
            return "-"
        return f"{v['median_us']:.1f} / {v['p99_us']:.1f}"
    if v is None:
        return "-"
    if isinstance(v, float) and prec is not None:
        return f"{v:.{prec}f}"
    return str(v)


def format_markdown(rows: list[dict], sensors: str, wall_s: float, workers: int) -> str:
    head = "| " + " | ".join(title for _, title, _ in COLUMNS) + " |"
    rule = "|" + "|".join("---" for _ in COLUMNS) + "|"
    body = ["| " + " | ".join(_cell(m, key, prec) for key, _, prec in COLUMNS) + " |" for m in rows]
    notes = [
        "",
        f"Sensors: `{sensors}`. {len(rows)} runs in {wall_s:.1f} s on {workers} worker(s).",
        "Estimate errors over t >= 5 s (truth: the measured gamma, alpha). h/V settling: within 40 ft / "
        "2 ft/s of the final command to the end. Max dev: lag behind the filtered demand for a step in "
        "that channel, else the largest excursion. NEES: mean over the UKF corrections after 5 s of the "
        "(gamma, alpha) normalised estimation error squared; about 2 for a consistent filter.",
    ]
    if rows and rows[0].get("estimator_loop_is_whole_cycle"):
        notes += ["", "Kernels: compiled. The estimator runs inside the flight computer's one compiled call per "
                      "cycle: est. step is that whole cycle (law and estimator); the UKF correction is its "
                      "filterpy task. `[fcs] kernels = \"reference\"` times the estimator's own calls."]
    if rows and rows[0].get("command"):
        notes += ["", "Re-fly any row bit for bit (its scenario is in this folder's runs/):", ""]
        notes += [f"- {m['scenario']} / {m['plant_preset']} / {m['row']}: `{m['command']}`" for m in rows]
    return "\n".join([f"# Observer comparison ({sensors} sensors)", "", head, rule, *body, *notes]) + "\n"


def plot_comparison(group: list[dict], title: str, path: str | Path) -> Path:
    """alpha and gamma estimate errors, altitude and speed of every row of one (scenario, plant)."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharex=True)
    ax = axes.ravel()
    for m in group:
        h = m.get("_plot")
        if not h or len(h["t_s"]) == 0:
            continue
        t = h["t_s"]
        label = m["row"] + (" (diverged)" if m.get("diverged") else "")
        ax[0].plot(t, np.degrees(h["alpha_rad"] - h["alpha_est_rad"]), label=label)
        ax[1].plot(t, np.degrees(h["gamma_rad"] - h["gamma_est_rad"]), label=label)
        ax[2].plot(t, h["h_ft"], label=label)
        ax[3].plot(t, h["V_fps"], label=label)
    if group and group[0].get("_plot") is not None and len(group[0]["_plot"]["t_s"]):
        ref = group[0]["_plot"]
        ax[2].plot(ref["t_s"], ref["h_filt_ft"], "k--", lw=0.8, label="h_d (filtered)")
        ax[3].plot(ref["t_s"], ref["V_filt_fps"], "k--", lw=0.8, label="V_d (filtered)")
    ax[0].set_ylabel("alpha truth - estimate [deg]")
    ax[1].set_ylabel("gamma truth - estimate [deg]")
    ax[0].set_yscale("symlog", linthresh=1e-2)   # linear within +-0.01 deg, log beyond
    ax[1].set_yscale("symlog", linthresh=1e-4)
    ax[2].set_ylabel("altitude [ft]")
    ax[3].set_ylabel("airspeed [ft/s]")
    return finish_figure(fig, axes, title, path, dpi=80)
