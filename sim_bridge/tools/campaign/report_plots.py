"""The PNGs of a campaign report (matplotlib, Agg).

- envelopes.png: altitude, altitude tracking error h - h_d, airspeed error V - V_d and elevator over
  time: median, 25-75 % and 5-95 % bands over the runs (from each run's decimated history), the
  worst run of the report's `worst_by` criterion overlaid in red;
- settling.png: altitude (and speed) settling time against each numeric dispersed parameter; runs that
  never settle are drawn as red crosses along the top edge;
- pass_fail_map.png: passed and failed runs over the two parameters that matter most
  (sim_bridge.tools.campaign.stats: how they are picked).
"""
from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MAX_PARAM_PANELS = 12


def _stack(histories: dict[int, dict], channel) -> tuple[np.ndarray, np.ndarray]:
    """(t, [runs x samples]) padded with NaN (runs that stopped early are shorter)."""
    runs = sorted(histories)
    n = max((len(histories[r]["t_s"]) for r in runs), default=0)
    out = np.full((len(runs), n), np.nan)
    t = np.full(n, np.nan)
    for i, r in enumerate(runs):
        h = histories[r]
        y = channel(h)
        out[i, : len(y)] = y
        if len(h["t_s"]) == n:
            t = np.asarray(h["t_s"], dtype=float)
    return t, out


def _f(h: dict, key: str) -> np.ndarray:
    return np.asarray(h[key], dtype=float)


CHANNELS = (
    ("altitude change h - h(0) [ft]", lambda h: _f(h, "h_ft") - float(h["h_ft"][0])),
    ("altitude error h - h_d [ft]", lambda h: _f(h, "h_ft") - _f(h, "h_d_ft")),
    ("airspeed error V - V_d [ft/s]", lambda h: _f(h, "V_fps") - _f(h, "V_d_fps")),
    ("elevator [deg]", lambda h: _f(h, "elevator_deg")),
)


def plot_envelopes(histories: dict[int, dict], worst_run: int | None, worst_by: str, path: Path) -> Path:
    histories = {r: h for r, h in histories.items() if len(h.get("t_s", ())) > 0}
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharex=True)
    for ax, (label, fn) in zip(axes.ravel(), CHANNELS):
        if histories:
            t, y = _stack(histories, fn)
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)   # all-NaN columns after early stops
                p = np.nanpercentile(y, [5, 25, 50, 75, 95], axis=0)
            ax.fill_between(t, p[0], p[4], color="C0", alpha=0.18, lw=0, label="5-95 %")
            ax.fill_between(t, p[1], p[3], color="C0", alpha=0.35, lw=0, label="25-75 %")
            ax.plot(t, p[2], color="C0", lw=1.2, label="median")
            if worst_run is not None and worst_run in histories:
                h = histories[worst_run]
                ax.plot(np.asarray(h["t_s"], dtype=float), fn(h), color="C3", lw=1.0,
                        label=f"worst ({worst_by}): run {worst_run}")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"Envelopes over {len(histories)} runs")
    return _save(fig, path)


def _settling_metrics(spec) -> list[str]:
    cmd = spec.base.get("commands", {}) if isinstance(spec.base.get("commands"), dict) else {}
    out = []
    if cmd.get("altitude_steps") or not cmd.get("speed_steps"):
        out.append("altitude_settling_time_s")
    if cmd.get("speed_steps"):
        out.append("speed_settling_time_s")
    return out


def plot_settling(spec, rows: list[dict], params: dict[str, np.ndarray], path: Path) -> Path | None:
    if not params:
        return None
    names = list(params)[:MAX_PARAM_PANELS]
    metrics = _settling_metrics(spec)
    cols = min(4, len(names))
    prow = -(-len(names) // cols)
    fig, axes = plt.subplots(prow * len(metrics), cols, figsize=(3.4 * cols, 2.8 * prow * len(metrics)),
                             squeeze=False)
    for mi, metric in enumerate(metrics):
        y = np.asarray([r.get(metric) if r.get(metric) is not None else np.nan for r in rows], dtype=float)
        never = ~np.isfinite(y)
        top = (np.nanmax(y) if np.any(~never) else 1.0) * 1.08 + 1e-9
        for j, name in enumerate(names):
            ax = axes[mi * prow + j // cols, j % cols]
            x = params[name]
            ax.plot(x[~never], y[~never], ".", ms=3, color="C0")
            if never.any():
                ax.plot(x[never], np.full(never.sum(), top), "x", ms=4, color="C3",
                        label=f"never settled ({int(never.sum())})")
                ax.legend(fontsize=6, loc="lower right")
            ax.set_xlabel(name, fontsize=8)
            ax.set_ylabel(metric.replace("_time_s", " [s]"), fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
    for k in range(len(names), prow * cols):
        for mi in range(len(metrics)):
            axes[mi * prow + k // cols, k % cols].axis("off")
    fig.suptitle("Settling time versus each dispersed parameter")
    return _save(fig, path)


def plot_pass_fail_map(rows: list[dict], params: dict[str, np.ndarray], axes_names: list[str], metric: str | None,
                       scores: dict, path: Path) -> Path | None:
    if not axes_names:
        return None
    passed = np.asarray([bool(r.get("pass")) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 6))
    x = params[axes_names[0]]
    if len(axes_names) > 1:
        y, ylabel = params[axes_names[1]], f"{axes_names[1]} (score {scores[axes_names[1]]:.2f})"
    else:
        y = np.asarray([r.get(metric) if r.get(metric) is not None else np.nan for r in rows], dtype=float)
        ylabel = metric
    ax.plot(x[passed], y[passed], "o", ms=4, color="C2", alpha=0.7, label=f"pass ({int(passed.sum())})")
    ax.plot(x[~passed], y[~passed], "x", ms=6, color="C3", label=f"fail ({int((~passed).sum())})")
    ax.set_xlabel(f"{axes_names[0]} (score {scores[axes_names[0]]:.2f})")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Pass/fail over the two parameters that matter most")
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
