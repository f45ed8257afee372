"""Join the two processes' outputs into one run folder and say how the run went."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from fcs.runtime.executive.perf_io import load_histogram, load_perf
from fcs.runtime.executive.report import format_timing_table, timing_report, write_timing_json, write_timing_png
from fcs.runtime.process.lifecycle import EXIT_DIVERGED, EXIT_FAILED, EXIT_OK
from sim_bridge.app.history import load_history, merge_histories, save_history
from sim_bridge.tools.cli.run_parts import drop_verified_parts
from sim_bridge.tools.cli.rundir import write_json
from sim_bridge.tools.cli.standby_pair import combine_lanes, lane_line, lane_metrics
from sim_bridge.tools.cli.summary import format_summary
from sim_bridge.tools.cli.telemetry_args import merge_run_recording
from sim_bridge.tools.inprocess_loop import RunResult
from sim_bridge.tools.metrics import compute_metrics


def read_json(path: Path) -> dict:
    """A JSON file's object, {} if it is missing or unreadable."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _read_history(path: Path) -> dict:
    try:
        return load_history(path)
    except (OSError, ValueError):
        return {}


def clock_figures(fcs: dict) -> dict | None:
    """timing.json's `clock`: the plant's clock against the fcs's as the fcs estimated it (fcs.icd.clock_sync).
    The latency above is a round trip on the plant's clock and needs none of it; these do."""
    ts = fcs.get("timesync") or {}
    if ts.get("offset_us") is None:
        return None
    return {"offset_us": ts["offset_us"], "offset_uncertainty_us": ts.get("offset_uncertainty_us"),
            "drift_ppm": ts.get("drift_ppm"), "timesync_min_rtt_us": ts.get("min_rtt_us"),
            "offset_jumps": ts.get("offset_jumps"), "downlink_one_way_us": ts.get("downlink_one_way_us"),
            "sample_arrival_after_grid_us": fcs.get("sample_arrival_after_grid_us"),
            "note": "offset = plant clock - fcs clock; one-way figures on the estimate, each +- the uncertainty"}


def clock_line(clock: dict | None) -> str | None:
    """The clocks' line under the timing table (None without an estimate)."""
    if not clock:
        return None
    unc, down = clock.get("offset_uncertainty_us"), clock.get("downlink_one_way_us") or {}
    pm = f"+- {unc:.0f} us" if unc is not None else "no interval yet"
    return (f"  clock (plant - fcs)      offset {clock['offset_us']:.0f} us ({pm}), drift {clock['drift_ppm']} ppm; "
            f"one-way plant->fcs p50/p99 {down.get('p50')}/{down.get('p99')} us (each {pm})")


def write_timing(run_dir: Path, plant: dict, floor: dict | None = None, fcs: dict | None = None) -> dict | None:
    """timing.json and timing.png of a real-time run (fcs executive + plant latency + the clocks)."""
    try:
        perf = load_perf(run_dir / "fcs_perf.npz")
        latency = load_histogram(run_dir / "plant_latency.npz")
    except (OSError, ValueError, KeyError):
        return None
    fcs = fcs or {}
    rep = timing_report(perf, latency=latency, floor=floor, late_commands=plant.get("late_commands", 0),
                        extra={"plant_achieved_rate_hz": plant.get("achieved_rate_hz"),
                               "plant_slips": plant.get("slips"),
                               "plant_period_error_us": plant.get("period_error_us"),
                               "missing_at_deadline": plant.get("missing_at_deadline"),
                               "clock": clock_figures(fcs or {}),
                               "stale_cycles": fcs.get("stale_ticks"),
                               "fresh_cycles": fcs.get("fresh_ticks"),
                               "sample_arrival_after_grid_us": fcs.get("sample_arrival_after_grid_us"),
                               "phases_us": fcs.get("phases_us"),
                               "realtime_policy": {"fcs": (fcs.get("realtime_policy") or {}).get("detail"),
                                                   "plant": (plant.get("realtime_policy") or {}).get("detail")},
                               "host_steal": {"fcs": fcs.get("host_steal"), "plant": plant.get("host_steal")}})
    write_timing_json(run_dir / "timing.json", rep)
    write_timing_png(run_dir / "timing.png", perf, latency=latency)
    line = clock_line(rep["clock"])
    rep["_table"] = format_timing_table(rep) + (f"\n{line}" if line else "")
    return rep


def collect_results(sc, args, run_dir: Path, plant_rc, fcs_rc, stop_signal, wall_s: float,
                    proxy_stats: dict | None, drop_parts: bool = False) -> int:
    """Join both processes' outputs into the run folder, print the summary, return hsv's exit code;
    with `drop_parts`, then remove the parts the merged files verifiably hold (run_parts)."""
    plant = read_json(run_dir / "plant_summary.json")
    fcs = read_json(run_dir / "fcs_summary.json")
    lanes = plant.get("lanes") or {}
    fcs_hist = _read_history(run_dir / "fcs_history.npz")
    if lanes:    # a redundant pair: each step from the lane the plant applied
        fcs_hist = combine_lanes(fcs_hist, _read_history(run_dir / "fcs_b_history.npz"), lanes.get("switches", []))
    hist = merge_histories(_read_history(run_dir / "plant_history.npz"), fcs_hist)
    if not hist or len(hist.get("t_s", [])) == 0:
        print(f"hsv: error: no history was recorded (plant exit {plant_rc}, fcs exit {fcs_rc}); "
              f"see {run_dir}/plant.log and fcs.log", file=sys.stderr)
        return EXIT_FAILED
    tlm = _telemetry(run_dir, hist, args, plant, fcs)
    extra = _link_metrics(plant, fcs, tlm, proxy_stats)
    extra.update(plant_exit_code=plant_rc, fcs_exit_code=fcs_rc, stopped_by=stop_signal)
    lines = _summary_lines(args.mode, plant, fcs, tlm, proxy_stats)
    if lanes:
        extra["lanes"] = lane_metrics(lanes, fcs, read_json(run_dir / "fcs_b_summary.json"))
        lines.append(lane_line(extra["lanes"]))
    if args.mode == "realtime":
        rep = write_timing(run_dir, plant, getattr(args, "floor", None), fcs)
        if rep is not None:
            extra["timing"] = {k: rep[k] for k in ("period_error_us", "compute_us", "latency_us", "overruns",
                                                   "slips", "late_commands", "clock")}
            lines.append(rep.pop("_table"))
    result = RunResult(sc, args.mode, hist, bool(plant.get("diverged")), plant.get("divergence_reason", ""),
                       len(hist["t_s"]), plant.get("wall_time_s") or wall_s, {})
    code = finish(sc, result, run_dir, not args.no_plots, lines, extra)
    if drop_parts:
        _tidy(run_dir, bool(tlm.get("run_rrd")))
    if stop_signal:
        print(f"hsv: stopped by {stop_signal}; what was recorded is in {run_dir}")
        return EXIT_OK
    if code != EXIT_OK:
        return code
    if plant_rc not in (0, None) or fcs_rc not in (0, None):
        print(f"hsv: a process failed (plant exit {plant_rc}, fcs exit {fcs_rc}); see {run_dir}/plant.log "
              f"and fcs.log", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _tidy(run_dir: Path, rrd_merged: bool) -> None:
    """One copy of each thing: the verified parts go; a part kept is named with the reason."""
    tidy = drop_verified_parts(run_dir, rrd_merged)
    for name, why in tidy["kept"].items():
        print(f"hsv: kept {run_dir / name}: {why}", file=sys.stderr)


def _telemetry(run_dir: Path, hist: dict, args, plant: dict, fcs: dict) -> dict:
    """The run's merged recording (telemetry on) and both processes' telemetry figures."""
    tlm = merge_run_recording(run_dir, hist, getattr(args, "recording_id", None), args.telemetry_rate) \
        if getattr(args, "telemetry", "off") == "on" else {"run_rrd": None}
    for side, summ in (("plant", plant), ("fcs", fcs)):
        t = summ.get("telemetry") or {}
        tlm[f"{side}_rows_sent"] = t.get("rows_sent")
        tlm[f"{side}_rows_dropped"] = t.get("rows_dropped")
        tlm[f"{side}_problems"] = t.get("problems")
    return tlm


def _link_metrics(plant: dict, fcs: dict, tlm: dict, proxy_stats: dict | None) -> dict:
    """What metrics.json adds for a two-process run: the link as each side saw it."""
    extra = {
        "resends": plant.get("resends"), "late_commands": plant.get("late_commands"),
        "missing_at_deadline": plant.get("missing_at_deadline"),
        "plant_achieved_rate_hz": plant.get("achieved_rate_hz"),
        "fcs_achieved_rate_hz": fcs.get("achieved_rate_hz"),
        "latency_us": plant.get("latency_us"), "plant_rejects": plant.get("rejects"),
        "fcs_link_rejects": fcs.get("link_rejects"), "fcs_input_rejects": fcs.get("input_rejects"),
        "duplicates_answered": fcs.get("duplicates_answered"),
        "plant_failsafe": plant.get("failsafe"), "fcs_safe_mode_entries": fcs.get("safe_mode_entries"),
        "timesync": fcs.get("timesync"),
        "telemetry": tlm,
    }
    if proxy_stats is not None:
        extra["fault_proxy"] = proxy_stats
    return extra


def _summary_lines(mode: str, plant: dict, fcs: dict, tlm: dict, proxy_stats: dict | None) -> list[str]:
    """The two-process lines of the one-screen summary."""
    lat = plant.get("latency_us") or {}
    speed = (f"rates plant {plant.get('achieved_rate_hz')} Hz, fcs {fcs.get('achieved_rate_hz')} Hz"
             if mode == "realtime" else f"speed {plant.get('x_realtime')}x real time")
    lines = [f"  link                     resends {plant.get('resends')}   late commands "
             f"{plant.get('late_commands')}   step round trip / latency p50/p99 {lat.get('p50')}/"
             f"{lat.get('p99')} us   {speed}",
             f"  rejects                  plant {plant.get('rejects') or {}}   fcs {fcs.get('link_rejects') or {}}"]
    if tlm.get("run_rrd"):
        lines.append(f"  telemetry                {tlm['run_rrd']}  (rows plant {tlm['plant_rows_sent']}, fcs "
                     f"{tlm['fcs_rows_sent']}; dropped plant {tlm['plant_rows_dropped']}, fcs "
                     f"{tlm['fcs_rows_dropped']}); open with: rerun {tlm['run_rrd']}")
    elif tlm.get("merge_error"):
        lines.append(f"  telemetry                merge failed ({tlm['merge_error']}); per-process files: {tlm['parts']}")
    if proxy_stats is not None:
        up, down = proxy_stats.get("up", {}), proxy_stats.get("down", {})
        lines.append(f"  fault proxy              up: lost {up.get('dropped_loss')} dup {up.get('duplicated')} "
                     f"reord {up.get('reordered')} corrupt {up.get('corrupted')} outage {up.get('dropped_outage')};"
                     f"  down: lost {down.get('dropped_loss')} dup {down.get('duplicated')} "
                     f"reord {down.get('reordered')} corrupt {down.get('corrupted')} outage {down.get('dropped_outage')}")
    return lines


def finish(sc, result, run_dir, plots: bool, extra_lines=None, extra_metrics=None) -> int:
    """Write metrics.json, history.npz and the plot; print the summary; return the exit code."""
    m = compute_metrics(result.history, sc, result.mode, result.diverged, result.divergence_reason)
    m["wall_time_s"] = round(result.wall_s, 3)
    if result.wall_s > 0:
        m["x_realtime"] = round(result.steps_run * sc.dt_s / result.wall_s, 2)
    m.update(extra_metrics or {})
    m.update(result.extra)
    write_json(run_dir / "metrics.json", m)
    save_history(run_dir / "history.npz", result.history)
    if plots and result.steps_run > 1:
        from sim_bridge.tools.plots import plot_run  # matplotlib: only when a plot is drawn
        plot_run(result.history, f"{sc.name}: {sc.description}", run_dir / f"{sc.name}.png",
                 observer=sc.uses_observer)
    print(format_summary(m, run_dir, extra_lines))
    if result.diverged:
        print(f"hsv: the vehicle diverged ({result.divergence_reason}) at t = "
              f"{result.steps_run * sc.dt_s:.2f} s; what was recorded is in {run_dir}", file=sys.stderr)
        return EXIT_DIVERGED
    return EXIT_OK
