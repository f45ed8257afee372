"""`hsv compare-observers`: fig6 and fig7 with every estimator on the nominal and the corner plant.

Rows (sim_bridge.compare_run.ROWS): truth (gamma, alpha measured; the reference), smo-model, smo-nn,
ukf (V, h, q) and ukf+ins (V, h, q and the INS pitch theta). Each row flies fig6 (2000 ft step) and
fig7 (100 ft/s step) on the `nominal` and `paper-corner` plants with the chosen sensor preset (same
seed for all rows, so every estimator sees the same noise); the flight computer gets the matching
sensor datasheet and the UKF its tuning from it (fcs.estimation.ukf_tuning), as in every mode. The
actuators are the scenarios' (ideal). The runs go to a
process pool (2 workers by default, one per core). Writes compare.json, compare.md and one PNG per
(scenario, plant) into the run folder.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from sim_bridge.cli.rundir import write_json
from sim_bridge.compare_report import format_markdown, plot_comparison
from sim_bridge.compare_run import ROWS, build_scenario, run_timed

SCENARIOS = ("fig6", "fig7")
PLANTS = ("nominal", "paper-corner")


def _job(args: tuple) -> dict:
    scenario, plant, row, sensors, duration_s, seed = args
    sc = build_scenario(scenario, plant, row, sensors, duration_s, seed)
    m = run_timed(sc, row)
    m["plant_preset"] = plant
    return m


def jobs(sensors: str, duration_s: float | None, seed: int, rows=None, scenarios=SCENARIOS,
         plants=PLANTS) -> list[tuple]:
    """Every (scenario, plant, row) combination; UKF rows first (the longest runs)."""
    rows = list(rows or ROWS)
    bad = [r for r in rows if r not in ROWS]
    if bad:
        raise ValueError(f"unknown comparison row(s) {', '.join(bad)}; known: {', '.join(ROWS)}")
    out = [(s, p, r, sensors, duration_s, seed) for s in scenarios for p in plants for r in rows]
    return sorted(out, key=lambda j: 0 if j[2].startswith("ukf") else 1)


def run_comparison(out_dir: str | Path, sensors: str = "ideal", duration_s: float | None = None,
                   workers: int = 2, seed: int = 1, rows=None, scenarios=SCENARIOS,
                   plants=PLANTS) -> dict:
    """Run the comparison, write compare.json / compare.md / PNGs into out_dir; returns the summary."""
    out_dir = Path(out_dir)
    todo = jobs(sensors, duration_s, seed, rows, scenarios, plants)
    for scenario, plant, row, *_ in todo:   # check every scenario before spending minutes
        build_scenario(scenario, plant, row, sensors, duration_s, seed)
    workers = max(1, min(int(workers), os.cpu_count() or 1, len(todo)))
    t0 = time.perf_counter()
    if workers == 1:
        results = [_job(j) for j in todo]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(_job, todo))
    wall = time.perf_counter() - t0
    order = {(s, p, r): i for i, (s, p, r) in enumerate(
        (s, p, r) for s in scenarios for p in plants for r in (rows or ROWS))}
    results.sort(key=lambda m: order[(m["scenario"], m["plant_preset"], m["row"])])
    plots = {}
    for s in scenarios:
        for p in plants:
            group = [m for m in results if m["scenario"] == s and m["plant_preset"] == p]
            path = out_dir / f"compare-{s}-{p}.png"
            plot_comparison(group, f"{s} on the {p} plant, {sensors} sensors", path)
            plots[f"{s}/{p}"] = path.name
    table = [{k: v for k, v in m.items() if not k.startswith("_")} for m in results]
    summary = {"sensors": sensors, "duration_s": duration_s, "seed": seed, "workers": workers,
               "wall_s": round(wall, 1), "runs": len(table), "rows": table, "plots": plots}
    write_json(out_dir / "compare.json", summary)
    md = format_markdown(table, sensors, wall, workers)
    tmp = out_dir / "compare.md.tmp"
    tmp.write_text(md)
    tmp.replace(out_dir / "compare.md")
    return summary
