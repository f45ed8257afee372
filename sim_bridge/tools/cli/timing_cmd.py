"""`hsv timing`: a HIL-style timing test of both processes in real time.

Measures the machine's floor first (a bare loop at the same rate, no work, in a process of its own with
the loops' real-time policy and the plant's waiting: fcs.runtime.executive.floor), then runs the scenario
with both processes in real time while a second floor process counts the machine's own stalls (wake-ups
1 ms late or more), and writes timing.json and timing.png into the run folder: achieved rate, period
error, the control cycle by phase, compute time per task, sensor-to-actuator latency, overruns, slips,
stale cycles, late samples and commands, the CPU time the host stole, and the verdict against the
issue-18 figures (judged only when the host stole under 2 % of the CPU time).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from fcs.runtime.executive.perf import C_FIRST_START_NS
from fcs.runtime.executive.report import write_timing_json
from fcs.runtime.executive.steal import StealMeter, format_steal
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT
from sim_bridge.tools.cli.run_cmd import add_passthrough_arguments, load_checked
from sim_bridge.tools.cli.rundir import RunDirError, new_run_dir
from sim_bridge.tools.cli.telemetry_args import add_telemetry_arguments
from sim_bridge.tools.cli.two_process import run_two_process
from sim_bridge.tools.scenario import write_resolved_scenario

HELP = "Real-time timing test of both processes (timing.json, timing.png, a one-screen table)."
FLOOR_PRIORITY = 49          # one below the plant's SCHED_FIFO priority: it never delays a loop
STEAL_JUDGED_BELOW_PCT = 2.0
TARGETS = {"stale_cycles_pct": 1.0, "control_overruns_pct": 0.5, "control_p99_us": 100.0, "latency_p99_us": 500.0,
           "slips_vs_floor_misses": 1.5}


def add_arguments(p) -> None:
    p.add_argument("--scenario", default="fig2", help="scenario to fly (default fig2)")
    p.add_argument("--duration", type=float, default=60.0, help="seconds of real time (default 60)")
    p.add_argument("--rate", type=int, default=1000, help="loop rate of both processes [Hz] (default 1000)")
    p.add_argument("--floor-seconds", type=float, default=5.0,
                   help="length of the bare-loop floor measurement before the run [s] (default 5)")
    p.add_argument("--no-rt", action="store_true",
                   help="no real-time scheduling in the processes and the floors (SCHED_OTHER, no memory lock)")
    p.add_argument("--pin", action="store_true", help="pin the plant to CPU 0 and the fcs to CPU 1")
    p.add_argument("--spin-margin-us", type=float, default=50.0,
                   help="the plant's spin margin after its absolute sleep, also the floors' (default 50)")
    p.add_argument("--out", help="run folder (default: a new folder under logs/)")
    add_telemetry_arguments(p)
    add_passthrough_arguments(p)


def _floor_process(run_dir: Path, name: str, seconds: float, args, until: Path | None = None):
    argv = [sys.executable, "-m", "fcs.runtime.executive.floor", "--seconds", f"{seconds:g}", "--rate", str(args.rate),
            "--spin-margin-us", f"{int(args.spin_margin_us)}", "--rt-priority", str(FLOOR_PRIORITY),
            "--out", str(run_dir / f"{name}.json")] + (["--no-rt"] if args.no_rt else [])
    if until is not None:
        argv += ["--until-file", str(until)]
    return subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)


def _read(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def main(args) -> int:
    if args.rate <= 0 or 1_000_000 % args.rate:
        print(f"hsv: error: --rate {args.rate} must divide 1 MHz (a whole number of microseconds per step)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    args.mode = "realtime"
    args.no_plots = False
    args.faults = None
    sc = load_checked(args)
    if sc is None:
        return EXIT_BAD_INPUT
    try:
        run_dir = new_run_dir(f"timing-{sc.name}", args.out)
    except RunDirError as exc:
        print(f"hsv: error: {exc}; nothing was started or written", file=sys.stderr)
        return EXIT_BAD_INPUT
    write_resolved_scenario(args.scenario, run_dir / "scenario.toml", duration_s=args.duration,
                            dt_s=1.0 / args.rate)
    print(f"measuring the machine's floor: a bare loop at {args.rate} Hz for {args.floor_seconds:g} s "
          f"({'SCHED_OTHER' if args.no_rt else 'SCHED_FIFO'}, absolute sleeps, {args.spin_margin_us:g} us spin) ...")
    _floor_process(run_dir, "floor", args.floor_seconds, args).wait()
    args.floor = _read(run_dir / "floor.json")
    rt = ["--no-rt"] if args.no_rt else []
    args.fcs_args = rt + (["--pin-cpu", "1"] if args.pin else []) + args.fcs_args
    args.plant_args = (rt + (["--pin-cpu", "0"] if args.pin else []) + [f"--spin-margin-us={args.spin_margin_us:g}"]
                       + args.plant_args)
    print(f"running {sc.name} in real time for {args.duration:g} s at {args.rate} Hz, the floor counting the "
          f"machine's stalls meanwhile ...")
    until = run_dir / "floor_during_run.stop"
    during = _floor_process(run_dir, "floor_during_run", args.duration + 120.0, args, until)
    steal = StealMeter().start()
    try:
        code = run_two_process(sc, args, run_dir)
    finally:
        until.touch()
        try:
            during.wait(10.0)
        except subprocess.TimeoutExpired:
            during.kill()
            during.wait()
    run_steal = steal.stop()
    judge(run_dir, _read(run_dir / "floor_during_run.json"), run_steal)
    return code


def verdict(t: dict, floor_during: dict | None, steal: dict) -> dict:
    """The issue-18 figures of one timing run, each {value, target, met}, and whether the run is judged."""
    cycles = max(1, t.get("cycles_run") or 1)
    ctl = (t.get("tasks") or {}).get("control") or {}
    misses = (floor_during or {}).get("misses_over_1ms")
    if misses is not None and floor_during.get("duration_s"):   # the floor runs a little longer than the loops
        misses = round(misses * min(1.0, (t.get("duration_s") or 0.0) / floor_during["duration_s"]), 1)
    slips = max(t.get("slips") or 0, t.get("plant_slips") or 0)
    rows = {
        "stale_cycles_pct": round(100.0 * (t.get("stale_cycles") or 0) / cycles, 3),
        "control_overruns_pct": round(100.0 * (ctl.get("overruns") or 0) / cycles, 3),
        "control_p99_us": (ctl.get("compute_us") or {}).get("p99"),
        "latency_p99_us": (t.get("latency_us") or {}).get("p99"),
        "slips_vs_floor_misses": None if misses is None else (slips, misses),
    }
    out = {}
    for name, value in rows.items():
        target = TARGETS[name]
        if name == "slips_vs_floor_misses":
            met = None if value is None else value[0] <= target * value[1]
        else:
            met = None if value is None else value <= target
        out[name] = {"value": value, "target": target, "met": met}
    pct = steal.get("steal_pct")
    judged = pct is not None and pct < STEAL_JUDGED_BELOW_PCT
    return {"judged": judged, "steal_pct": pct, "figures": out,
            "all_met": judged and all(v["met"] for v in out.values())}


def slips_near_stalls(slips_per_s, first_start_ns: int, miss_mono_ns) -> dict:
    """The flight computer's slips (per second of its loop, from `first_start_ns` [ns]) split by whether the
    floor saw a stall of the machine (a miss over 1 ms, at miss_mono_ns [ns]) in the same second or the one
    before or after: {"with_a_stall": n, "without": n, "seconds_with_slips": n, "seconds_with_misses": n}."""
    sps = np.asarray(slips_per_s)
    miss_s = {int((t - first_start_ns) // 1_000_000_000) for t in miss_mono_ns if t >= first_start_ns}
    with_stall = without = 0
    for sec in np.flatnonzero(sps).tolist():
        if miss_s & {sec - 1, sec, sec + 1}:
            with_stall += int(sps[sec])
        else:
            without += int(sps[sec])
    return {"with_a_stall": with_stall, "without": without, "seconds_with_slips": int(np.count_nonzero(sps)),
            "seconds_with_misses": len(miss_s)}


def _fcs_slips_near_stalls(run_dir: Path, floor_during: dict | None) -> dict | None:
    if not floor_during or "miss_mono_ns" not in floor_during or not (run_dir / "fcs_perf.npz").is_file():
        return None
    with np.load(run_dir / "fcs_perf.npz") as z:
        return slips_near_stalls(z["slips_per_s"], int(z["counters"][C_FIRST_START_NS]), floor_during["miss_mono_ns"])


def judge(run_dir: Path, floor_during: dict | None, steal: dict) -> None:
    """Add the floor during the run, the steal and the verdict to timing.json; print them."""
    path = run_dir / "timing.json"
    t = _read(path)
    if t is None:
        return
    t["floor_during_run"] = floor_during
    t.setdefault("host_steal", {})["run"] = steal
    t["acceptance"] = v = verdict(t, floor_during, steal)
    t["fcs_slips_near_stalls"] = near = _fcs_slips_near_stalls(run_dir, floor_during)
    write_timing_json(path, t)
    if near is not None:
        print(f"  fcs slips within a second of a stall the floor saw: {near['with_a_stall']}, without one: "
              f"{near['without']}")
    print(f"  host steal during the run: {format_steal(steal)}"
          + ("" if v["judged"] else f" (over {STEAL_JUDGED_BELOW_PCT:g} %: reported, not judged)"))
    for name, f in v["figures"].items():
        val = f["value"]
        shown = (f"{val[0]} slips vs {val[1]} floor misses > 1 ms" if name == "slips_vs_floor_misses" and val
                 else val)
        mark = "-" if f["met"] is None else ("met" if f["met"] else "NOT MET")
        print(f"  {name:<24} {str(shown):<34} target <= {f['target']:g}{'x' if name == 'slips_vs_floor_misses' else ''}"
              f"  {mark}")
