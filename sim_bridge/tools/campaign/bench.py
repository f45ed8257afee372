"""`hsv campaign --bench`: throughput, scaling and engine overhead of campaigns (figures, not a test).

Three measurements of the same dispersed fig6 flights (box_scale 1.0, `--bench-duration` s each,
default 60 s, in process):
  1. serial:    the flights one after the other in this process, no engine (the reference cost of a run);
  2. 1 worker:  `--bench-runs` runs (default 8) on an embedded 1-worker cluster;
  3. 2 workers: twice as many runs on an embedded 2-worker cluster.
Throughput is runs per second from the first submission to the last row written (cluster start-up is
reported apart); scaling efficiency = 2-worker throughput / (2 x 1-worker throughput); engine overhead
per run = the time a worker thread spends outside a run, per run (scheduling, result transfer, waiting
for the driver that writes the rows), as a % of a run's wall time. Each measurement also reports the
machine's busy cores not accounted for by the campaign (`other_load_cores`): figures taken while other
work ran (other_load_cores above about 0.1) are flagged and should be measured again.
"""
from __future__ import annotations

import io
import tempfile
import time
from pathlib import Path

from sim_bridge.tools.campaign.machine import LoadMeter
from sim_bridge.tools.campaign.orchestrate import Options, execute
from sim_bridge.tools.campaign.spec import parse_spec
from sim_bridge.tools.campaign.task import run_flight
from sim_bridge.tools.cli.rundir import new_run_dir, write_json

QUIET_LIMIT_CORES = 0.1


class BenchInterrupted(RuntimeError):
    """A measurement that did not run all its runs (stopped): its figures would mean nothing."""


def bench_spec(runs: int, duration_s: float) -> dict:
    return {"campaign": {"name": "bench", "base": "fig6", "runs": runs, "seed": 1},
            "scenario": {"duration_s": duration_s},
            "dispersion": [{"dist": "box_scale", "scale": 1.0},
                           {"key": "sensors.seed", "dist": "integer", "low": 0, "high": 1000}],
            "criterion": [{"metric": "diverged", "equals": False}]}


def serial_baseline(runs: int, duration_s: float) -> dict:
    from sim_bridge.tools.campaign.derive import derive_run
    spec = parse_spec(bench_spec(runs, duration_s), "bench")
    warm = derive_run(parse_spec(bench_spec(1, 1.0), "bench"), 0)   # first-call costs, as the workers' warm-up
    run_flight({"index": 0, "mode": "inprocess", "scenario": warm.scenario, "history_rate_hz": 10.0,
                "elevator_rate_from_s": 1.0})
    meter = LoadMeter()
    meter.start()
    walls, flights, cpus = [], [], []
    for i in range(runs):
        plan = derive_run(spec, i)
        r = run_flight({"index": i, "mode": "inprocess", "scenario": plan.scenario, "history_rate_hz": 10.0,
                        "elevator_rate_from_s": 1.0})
        walls.append(r["task_wall_s"])
        flights.append(r["flight_wall_s"])
        cpus.append(r["cpu_s"])
    load = meter.stop()
    out = {"runs": runs, "task_wall_mean_s": round(sum(walls) / runs, 4),
           "flight_wall_mean_s": round(sum(flights) / runs, 4), "runs_per_s": round(runs / sum(walls), 4), **load}
    out["other_load_cores"] = round(load["machine_busy_cores"] - sum(cpus) / load["interval_s"], 3) \
        if load.get("machine_busy_cores") is not None else None
    return out


def engine_phase(workers: int, runs: int, duration_s: float, folder: Path) -> dict:
    spec = parse_spec(bench_spec(runs, duration_s), "bench")
    folder.mkdir(parents=True, exist_ok=True)
    code = execute(spec, folder, Options(workers=workers, stream=io.StringIO(), log_every_s=1e9))
    if code != 0:
        raise BenchInterrupted(f"the {workers}-worker measurement ended with exit code {code}; no figures")
    import json
    camp = json.loads((folder / "report.json").read_text())["campaign"]
    return {"workers": workers, "startup_s": camp.get("startup_s"), **camp["timing"]}


def run_campaign_bench(runs_per_worker: int = 8, duration_s: float = 60.0) -> dict:
    t0 = time.monotonic()
    serial = serial_baseline(runs_per_worker, duration_s)
    with tempfile.TemporaryDirectory(prefix="hsv-campaign-bench-") as tmp:
        one = engine_phase(1, runs_per_worker, duration_s, Path(tmp) / "w1")
        two = engine_phase(2, 2 * runs_per_worker, duration_s, Path(tmp) / "w2")
    eff = two["runs_per_s"] / (2.0 * one["runs_per_s"])
    noisy = [name for name, ph in (("serial", serial), ("1 worker", one), ("2 workers", two))
             if (ph.get("other_load_cores") or 0.0) > QUIET_LIMIT_CORES]
    return {"flight_s": duration_s, "runs_per_worker": runs_per_worker, "serial": serial, "one_worker": one,
            "two_workers": two, "scaling_efficiency": round(eff, 4),
            "engine_overhead_pct_1w": one["engine_overhead_pct"], "engine_overhead_pct_2w": two["engine_overhead_pct"],
            "one_worker_vs_serial": round(one["runs_per_s"] / serial["runs_per_s"], 4),
            # CPU seconds a run costs with 1 worker / with 2 (1.0: two runs side by side do not slow each
            # other down; independent of other work on the machine, unlike the throughput)
            "cpu_per_run_1w_over_2w": round(one["task_cpu_mean_s"] / two["task_cpu_mean_s"], 4),
            "noisy_phases": noisy, "bench_wall_s": round(time.monotonic() - t0, 1)}


def format_campaign_bench(r: dict) -> str:
    s, a, b = r["serial"], r["one_worker"], r["two_workers"]

    def load(ph):
        return f"other load {ph.get('other_load_cores')} cores, loadavg {ph.get('loadavg_1min')}"

    lines = [f"hsv campaign --bench: dispersed fig6 flights of {r['flight_s']:g} s in process",
             f"  serial, no engine        {s['runs_per_s']:.4f} runs/s   run {s['task_wall_mean_s']:.3f} s "
             f"(flight {s['flight_wall_mean_s']:.3f} s)   {load(s)}",
             f"  1 worker                 {a['runs_per_s']:.4f} runs/s   {a['runs']} runs in {a['run_phase_s']:.1f} s "
             f"(start-up {a['startup_s']} s)   overhead {a['engine_overhead_per_run_s'] * 1e3:.1f} ms/run = "
             f"{a['engine_overhead_pct']:.2f} %   row write {a['row_write_mean_ms']:.2f} ms   {load(a)}",
             f"  2 workers                {b['runs_per_s']:.4f} runs/s   {b['runs']} runs in {b['run_phase_s']:.1f} s "
             f"(start-up {b['startup_s']} s)   overhead {b['engine_overhead_per_run_s'] * 1e3:.1f} ms/run = "
             f"{b['engine_overhead_pct']:.2f} %   row write {b['row_write_mean_ms']:.2f} ms   {load(b)}",
             f"  scaling efficiency       {r['scaling_efficiency']:.3f}  (2-worker / (2 x 1-worker); target >= 0.85)",
             f"  1 worker / serial        {r['one_worker_vs_serial']:.3f}",
             f"  CPU per run 1w / 2w      {r['cpu_per_run_1w_over_2w']:.3f}  (1.0: runs side by side do not slow "
             "each other; not affected by other work)"]
    if r["noisy_phases"]:
        lines.append(f"  WARNING: other work used more than {QUIET_LIMIT_CORES} cores during: "
                     f"{', '.join(r['noisy_phases'])}; measure again on a quiet machine")
    return "\n".join(lines)


def main_bench(args) -> int:
    runs = args.bench_runs or 8
    if runs < 1 or not args.bench_duration > 0:
        print("hsv: error: --bench-runs must be >= 1 and --bench-duration positive")
        return 2
    folder = new_run_dir("campaign-bench", args.out)
    try:
        r = run_campaign_bench(runs, args.bench_duration)
    except BenchInterrupted as exc:
        print(f"hsv campaign --bench: {exc}")
        return 130
    write_json(folder / "campaign_bench.json", r)
    print(format_campaign_bench(r))
    print(f"  written                  {folder / 'campaign_bench.json'}")
    return 0
