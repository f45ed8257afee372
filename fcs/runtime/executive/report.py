"""timing.json, a one-screen table and a PNG from the executive's perf counters.

`timing_report()` gives the dict written to timing.json: rate_hz, duration_s, cycles,
period_error_us / compute_us / latency_us / floor_period_error_us {p50, p99, max, ...} [us],
overruns, slips, late_commands, and per-task compute. `jitter_ratio_p99` is the period
error p99 over the floor's p99 (None without a floor). All off the hot path.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.runtime.executive.perf import PerfCounters
from fcs.runtime.executive.phases import format_phase_table
from fcs.runtime.executive.steal import format_steal
from fcs.runtime.process.files import write_json_atomic

_EMPTY = {"count": 0, "min": None, "mean": None, "p50": None, "p99": None, "max": None,
          "underflow": 0, "overflow": 0}


def _perf_of(source) -> PerfCounters:
    perf = getattr(source, "perf", source)
    if not isinstance(perf, PerfCounters):
        raise TypeError(f"need an Executive or PerfCounters, got {type(source).__name__}")
    return perf


def _ratio(a, b):
    if a is None or b is None or b <= 0:
        return None
    return round(a / b, 2)


def timing_report(source, *, latency: LatencyHistogram | None = None, floor: dict | None = None,
                  late_commands: int = 0, duration_s: float | None = None,
                  extra: dict | None = None) -> dict:
    """The timing.json dict for an Executive (or its PerfCounters).

    latency: sensor-to-actuator histogram measured by the plant; floor: the dict returned by
    measure_spin_floor; late_commands: commands the plant received after their deadline;
    duration_s [s]: defaults to the span of cycle starts; extra: merged in last.
    """
    perf = _perf_of(source)
    s = perf.summary()
    floor_pe = dict(floor["period_error_us"]) if floor else dict(_EMPTY)
    rep = {
        "rate_hz": s["base_rate_hz"],
        "duration_s": round(perf.span_s() if duration_s is None else float(duration_s), 6),
        "cycles": s["cycles"],
        "cycles_run": s["cycles_run"],
        "ticks_skipped": s["ticks_skipped"],
        "period_error_us": s["period_error_us"],
        "compute_us": s["compute_us"],
        "interval_us": s["interval_us"],
        "latency_us": latency.summary_us() if latency is not None else dict(_EMPTY),
        "overruns": s["overruns"],
        "cycle_overruns": s["cycle_overruns"],
        "slips": s["slips"],
        "late_commands": int(late_commands),
        "late_samples": s["late_samples"],
        "rejected_ticks": s["rejected_ticks"],
        "task_faults": s["task_faults"],
        "floor_period_error_us": floor_pe,
        "floor_spin_margin_us": floor.get("spin_margin_us") if floor else None,
        "jitter_ratio_p99": _ratio(s["period_error_us"]["p99"], floor_pe["p99"]),
        "tasks": s["tasks"],
    }
    if extra:
        rep.update(extra)
    return rep


def write_timing_json(path, report: dict) -> Path:
    """Write `report` as indented JSON; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, report)
    return path


def _pct(n, total) -> str:
    return "-" if not total else f"{100.0 * n / total:.2f} %"


def _fmt(v, width=8):
    return f"{'-':>{width}}" if v is None else f"{v:>{width}.1f}"


def _row(label, d):
    return (f"  {label:<22}{_fmt(d.get('p50'))}{_fmt(d.get('p99'))}{_fmt(d.get('max'))}"
            f"{d.get('count', 0):>10}")


def format_timing_table(report: dict) -> str:
    """One screen of text: headline counts, the {p50, p99, max} rows, per-task compute."""
    r = report
    achieved = r["cycles_run"] / r["duration_s"] if r.get("duration_s") else None
    plant_rate = r.get("plant_achieved_rate_hz")
    lines = [
        f"timing: {r['rate_hz']} Hz for {r['duration_s']:.3f} s  cycles {r['cycles']} "
        f"(run {r['cycles_run']} + skipped {r['ticks_skipped']})  achieved "
        f"{'-' if achieved is None else f'{achieved:.1f}'} Hz"
        + (f" (plant {plant_rate} Hz)" if plant_rate is not None else ""),
        f"  overruns {r['overruns']}  cycle overruns {r['cycle_overruns']}  slips {r['slips']}  "
        f"late commands {r['late_commands']}  late samples {r['late_samples']}  "
        f"rejected ticks {r['rejected_ticks']}  faults {r['task_faults']}",
        f"  {'[us]':<22}{'p50':>8}{'p99':>8}{'max':>8}{'count':>10}",
        _row("period error", r["period_error_us"]),
        _row("floor period error", r["floor_period_error_us"]),
        _row("cycle compute", r["compute_us"]),
        _row("cycle interval", r["interval_us"]),
        _row("latency", r["latency_us"]),
    ]
    if r.get("plant_period_error_us"):
        lines.insert(5, _row("plant period error", r["plant_period_error_us"]))
    ratio = r.get("jitter_ratio_p99")
    lines.append(f"  jitter p99 / floor p99: {'-' if ratio is None else f'{ratio:.2f}x'}")
    if r.get("stale_cycles") is not None:
        arr = r.get("sample_arrival_after_grid_us") or {}
        lines.append(f"  fresh data: cycles on their own sample {r.get('fresh_cycles')}, stale cycles "
                     f"{r['stale_cycles']} ({_pct(r['stale_cycles'], r['cycles_run'])}), late samples "
                     f"{r['late_samples']}; samples arrive p50 {arr.get('p50')} / p99 {arr.get('p99')} us after "
                     f"the grid")
    steal = r.get("host_steal") or {}
    run_steal = steal.get("run") or steal.get("fcs")
    if run_steal:
        lines.append(f"  host steal during the run: {format_steal(run_steal)}")
    for who, line in (r.get("realtime_policy") or {}).items():
        if line:
            lines.append(f"  {who:<6} {line}")
    if r.get("phases_us"):
        lines.append(format_phase_table(r["phases_us"]))
    lines.append(f"  {'task compute [us]':<22}{'p50':>8}{'p99':>8}{'max':>8}{'runs':>10}"
                 f"{'budget':>8}{'over':>6}")
    for name, t in r["tasks"].items():
        c = t["compute_us"]
        lines.append(f"  {name[:22]:<22}{_fmt(c['p50'])}{_fmt(c['p99'])}{_fmt(c['max'])}"
                     f"{t['runs']:>10}{t['budget_us']:>8.0f}{t['overruns']:>6}")
    return "\n".join(lines)


def _hist_axes(ax, hist: LatencyHistogram | None, title: str) -> None:
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("us", fontsize=8)
    if hist is None or hist.count == 0:
        ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
        return
    counts = hist.counts[1:-1]
    nz = np.nonzero(counts)[0]
    edges = hist.bin_edges_us()
    if nz.size:
        hi = min(int(nz[-1]) + 2, counts.size)
        lo = max(int(nz[0]) - 1, 0)
        ax.stairs(counts[lo:hi], edges[lo:hi + 1], fill=True)
        ax.set_yscale("log")
    s = hist.summary_us()
    ax.set_title(f"{title}\np50 {s['p50']} p99 {s['p99']} max {s['max']} us"
                 f"  (under {s['underflow']}, over {s['overflow']})", fontsize=8)


def write_timing_png(path, source, latency: LatencyHistogram | None = None) -> Path:
    """PNG with period-error, compute-time and latency histograms and overruns per second."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # heavy: only when a PNG is drawn
    from matplotlib.figure import Figure  # (as above)

    perf = _perf_of(source)
    fig = Figure(figsize=(11, 7), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    _hist_axes(axes[0, 0], perf.period_error, "period error (start - scheduled)")
    _hist_axes(axes[0, 1], perf.cycle_compute, "cycle compute time")
    _hist_axes(axes[1, 0], latency, "sensor-to-actuator latency")
    ax = axes[1, 1]
    n = max(perf.seconds_used(), 1)
    t_s = np.arange(n)
    ax.bar(t_s - 0.2, perf.overruns_per_s[:n], width=0.4, align="center", label="task overruns")
    ax.bar(t_s + 0.2, perf.slips_per_s[:n], width=0.4, align="center", label="slips")
    ax.set_title(f"per second: {perf.task_overruns_total} overruns, {perf.slips} slips",
                 fontsize=9)
    ax.set_xlabel("s since first cycle", fontsize=8)
    ax.legend(fontsize=8)
    fig.suptitle(f"executive timing at {perf.info.base_rate_hz} Hz, "
                 f"{perf.ticks_elapsed} cycles", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")
    return path
