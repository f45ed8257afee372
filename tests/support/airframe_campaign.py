"""Dispersion campaign of the real airframe (issue 11), until `hsv campaign` (the Dask engine) lands.

Run r of a campaign with base seed S is fully determined by (S, r): numpy's Generator([S, r]) draws the
seven Table 1 deltas uniformly in +-2x their bounds and the sensor seed; r % 4 picks the manoeuvre
(+2000 ft, -2000 ft, +100 ft/s, -100 ft/s). Every run flies the `real-step` scenario's set-up
(realistic sensors and actuators, UKF, 1.5 deg initial alpha error) with that plant, seed and step,
for 60 s in process, on a multiprocessing pool (2 workers: one per core).

    .venv/bin/python tests/support/airframe_campaign.py --runs 200 --seed 1 --guidance paper --out logs/campaign-paper

writes campaign.json (every run's figures, the summary) and campaign.md, and prints the summary.
Per run: divergence; the largest commanded and applied |elevator| [deg] (the command as the plant
received it, float32 wire); its largest excursion from the trim elevator in the first second; altitude
settling (40 ft band) and final error; speed settling (2 ft/s band); the elevator's RMS rate [deg/s]
after 10 s (commanded and applied) and the share of its variance above 2 Hz.
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

BOUNDS = {"dm": 0.03, "dI": 0.02, "dS": 0.01, "dc": 0.01, "drho": 0.06, "dce": 0.03, "dCMa": 0.1}  # Table 1
KINDS = ("alt+", "alt-", "spd+", "spd-")
TRIM_ELEVATOR_RAD = -0.006946
TARGETS = {"alt_settle_s": 45.0, "alt_settle_ff_s": 25.0, "alt_final_ft": 20.0, "spd_settle_s": 12.0,
           "rms_rate_degps": 5.0, "pass_fraction": 0.99}


def run_spec(seed: int, index: int, scale: float = 2.0) -> dict:
    """The plant deltas, sensor seed and manoeuvre of run `index` (deterministic)."""
    rng = np.random.default_rng([seed, index])
    plant = {k: float(rng.uniform(-scale * b, scale * b)) for k, b in BOUNDS.items()}
    sensor_seed = int(rng.integers(1, 2 ** 31 - 1))
    kind = KINDS[index % len(KINDS)]
    return {"index": index, "plant": plant, "sensor_seed": sensor_seed, "kind": kind}


def build(spec: dict, guidance: str = "paper", duration_s: float = 60.0, base: str = "real-step"):
    from sim_bridge.tools.scenario import load_scenario
    kind = spec["kind"]
    size = 2000.0 if kind.startswith("alt") else 100.0
    size = -size if kind.endswith("-") else size
    commands = {"altitude_steps": [[0.0, size]]} if kind.startswith("alt") else {"speed_steps": [[0.0, size]]}
    return load_scenario(base, duration_s=duration_s, plant={"preset": "nominal", **spec["plant"]},
                         sensors={"suite": "air-data", "preset": "realistic", "seed": spec["sensor_seed"]},
                         commands=commands, fcs={"estimator": "ukf", "guidance": {"law": guidance}})


def elevator_figures(t: np.ndarray, dE_rad: np.ndarray, dt_s: float, after_s: float = 10.0) -> dict:
    """RMS rate [deg/s] of an elevator history after `after_s`, and the share of its variance above 2 Hz."""
    sel = t >= after_s
    if np.count_nonzero(sel) < 100:
        return {"rms_rate_degps": None, "hf_share": None}
    x = np.degrees(dE_rad[sel])
    rate = np.diff(x) / dt_s
    x = x - np.mean(x)
    p = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(len(x), dt_s)
    total = float(np.sum(p[1:]))
    return {"rms_rate_degps": float(np.sqrt(np.mean(rate ** 2))),
            "hf_share": float(np.sum(p[f > 2.0]) / total) if total > 0 else 0.0}


def fly(spec: dict, guidance: str = "paper", duration_s: float = 60.0) -> dict:
    """One run's figures (module docstring)."""
    from sim_bridge.tools.metrics import compute_metrics
    from sim_bridge.tools.inprocess_loop import run_inprocess
    sc = build(spec, guidance, duration_s)
    t0 = time.perf_counter()
    r = run_inprocess(sc)
    h = r.history
    m = compute_metrics(h, sc, "inprocess", r.diverged, r.divergence_reason)
    t, dE = h["t_s"], h["elevator_rad"]
    applied = h["elevator_applied_rad"]
    first = t < 1.0
    out = dict(spec, guidance=guidance, diverged=r.diverged, reason=r.divergence_reason,
               t_end_s=float(t[-1]) if len(t) else 0.0, wall_s=round(time.perf_counter() - t0, 2),
               limit_deg=math.degrees(sc.fcs.actuators.elevator_limit_rad),
               max_cmd_deg=float(np.degrees(np.nanmax(np.abs(dE)))),
               max_applied_deg=float(np.degrees(np.nanmax(np.abs(applied)))),
               first_second_deg=float(np.degrees(np.nanmax(np.abs(dE[first] - TRIM_ELEVATOR_RAD)))),
               alt_settle_s=m["altitude_settling_time_s"], alt_final_ft=m["altitude_final_error_ft"],
               spd_settle_s=m["speed_settling_time_s"], spd_final_fps=m["speed_final_error_fps"],
               alpha_rmse_deg=m.get("alpha_est_rmse_deg"), gamma_rmse_deg=m.get("gamma_est_rmse_deg"))
    cmd = elevator_figures(t, dE, sc.dt_s)
    app = elevator_figures(t, applied, sc.dt_s)
    out.update(rms_rate_degps=cmd["rms_rate_degps"], hf_share=cmd["hf_share"],
               rms_rate_applied_degps=app["rms_rate_degps"])
    return out


def _job(args):
    seed, index, guidance, duration_s = args
    return fly(run_spec(seed, index), guidance, duration_s)


def summarise(rows: list[dict], guidance: str) -> dict:
    alt = [r for r in rows if r["kind"].startswith("alt")]
    spd = [r for r in rows if r["kind"].startswith("spd")]
    alt_limit = TARGETS["alt_settle_ff_s"] if guidance == "feedforward" else TARGETS["alt_settle_s"]

    def alt_ok(r):
        return (not r["diverged"] and r["alt_settle_s"] is not None and r["alt_settle_s"] <= alt_limit
                and abs(r["alt_final_ft"]) <= TARGETS["alt_final_ft"])

    def spd_ok(r, kinds=("spd+", "spd-")):
        return not r["diverged"] and r["spd_settle_s"] is not None and r["spd_settle_s"] <= TARGETS["spd_settle_s"]

    def pct(xs, q):
        xs = [x for x in xs if x is not None]
        return round(float(np.percentile(xs, q)), 2) if xs else None

    tol = 1e-6   # the float32 wire rounds a command at the limit up by up to 1.5e-8 rad
    over = [r for r in rows if r["max_cmd_deg"] > r["limit_deg"] * (1 + tol)]
    return {
        "runs": len(rows), "guidance": guidance, "divergences": sum(r["diverged"] for r in rows),
        "commanded_above_limit": len(over),
        "max_cmd_deg": round(max(r["max_cmd_deg"] for r in rows), 3),
        "max_applied_deg": round(max(r["max_applied_deg"] for r in rows), 3),
        "first_second_deg": {"max": pct([r["first_second_deg"] for r in rows], 100),
                             "p50": pct([r["first_second_deg"] for r in rows], 50)},
        "altitude_runs": len(alt), "altitude_pass": sum(alt_ok(r) for r in alt), "altitude_limit_s": alt_limit,
        "alt_settle_s": {"p50": pct([r["alt_settle_s"] for r in alt], 50), "p99": pct([r["alt_settle_s"] for r in alt], 99),
                         "max": pct([r["alt_settle_s"] for r in alt], 100)},
        "alt_final_ft_max_abs": pct([abs(r["alt_final_ft"]) for r in alt if r["alt_final_ft"] is not None], 100),
        "speed_runs": len(spd), "speed_pass": sum(spd_ok(r) for r in spd),
        "speed_up_pass": sum(spd_ok(r) for r in spd if r["kind"] == "spd+"),
        "speed_up_runs": sum(r["kind"] == "spd+" for r in spd),
        "speed_down_pass": sum(spd_ok(r) for r in spd if r["kind"] == "spd-"),
        "speed_down_runs": sum(r["kind"] == "spd-" for r in spd),
        "spd_settle_s": {k: {"p50": pct([r["spd_settle_s"] for r in spd if r["kind"] == k], 50),
                             "max": pct([r["spd_settle_s"] for r in spd if r["kind"] == k], 100)} for k in ("spd+", "spd-")},
        "rms_rate_degps": {"p50": pct([r["rms_rate_degps"] for r in rows], 50),
                           "max": pct([r["rms_rate_degps"] for r in rows], 100)},
        "rms_rate_applied_degps_max": pct([r["rms_rate_applied_degps"] for r in rows], 100),
        "hf_share_max": pct([r["hf_share"] for r in rows], 100),
    }


def markdown(summary: dict, command: str) -> str:
    s = summary
    lines = [f"# Airframe campaign ({s['runs']} runs, guidance {s['guidance']})", "", f"`{command}`", "",
             "| figure | target | measured |", "|---|---|---|",
             f"| divergences | 0 | {s['divergences']} |",
             f"| commanded \\|dE\\| above the limit | never | {s['commanded_above_limit']} runs (max {s['max_cmd_deg']} deg) |",
             f"| altitude: settled (40 ft) within {s['altitude_limit_s']:g} s and \\|final\\| <= 20 ft | >= 99 % | "
             f"{s['altitude_pass']}/{s['altitude_runs']} (settling p50 {s['alt_settle_s']['p50']} s, max {s['alt_settle_s']['max']} s; "
             f"\\|final\\| max {s['alt_final_ft_max_abs']} ft) |",
             f"| speed: settled (2 ft/s) within 12 s | >= 99 % | {s['speed_pass']}/{s['speed_runs']} "
             f"(+100 ft/s: {s['speed_up_pass']}/{s['speed_up_runs']}, max {s['spd_settle_s']['spd+']['max']} s; "
             f"-100 ft/s: {s['speed_down_pass']}/{s['speed_down_runs']}, max {s['spd_settle_s']['spd-']['max']} s) |",
             f"| elevator RMS rate after 10 s | <= 5 deg/s | p50 {s['rms_rate_degps']['p50']}, max {s['rms_rate_degps']['max']} deg/s "
             f"(applied max {s['rms_rate_applied_degps_max']}) |",
             f"| first second: max \\|dE - trim\\| | a few deg | p50 {s['first_second_deg']['p50']}, max {s['first_second_deg']['max']} deg |",
             ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--start", type=int, default=0, help="first run index")
    ap.add_argument("--guidance", choices=("paper", "feedforward"), default="paper")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    jobs = [(a.seed, i, a.guidance, a.duration) for i in range(a.start, a.start + a.runs)]
    t0 = time.time()
    with mp.get_context("spawn").Pool(a.workers) as pool:
        rows = pool.map(_job, jobs, chunksize=1)
    summary = summarise(rows, a.guidance)
    summary["wall_s"] = round(time.time() - t0, 1)
    command = "tests/support/airframe_campaign.py " + " ".join(argv if argv is not None else sys.argv[1:])
    print(json.dumps(summary, indent=1))
    if a.out is not None:
        a.out.mkdir(parents=True, exist_ok=True)
        (a.out / "campaign.json").write_text(json.dumps({"summary": summary, "command": command, "rows": rows}, indent=1))
        (a.out / "campaign.md").write_text(markdown(summary, command))
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MAVLINK20", "1")
    sys.exit(main())
