"""`hsv compare-observers`: fig6 and fig7 with every estimator on the nominal and the corner plant,
as a small campaign on the campaign engine (sim_bridge.tools.campaign).

Rows (sim_bridge.tools.compare.run.ROWS): truth (gamma, alpha measured; the reference), smo-model, smo-nn,
ukf (V, h, q) and ukf+ins (V, h, q and the INS pitch theta). Each row flies fig6 (2000 ft step) and
fig7 (100 ft/s step) on the `nominal` and `paper-corner` plants with the chosen sensor preset (same
seed for all rows, so every estimator sees the same noise); with `realistic` sensors the UKF is
configured from the sensor datasheet (fcs.law.estimation.ukf_tuning, inside the law). The runs go to the
campaign engine (an embedded Dask cluster of `workers` processes, or an existing one by address) and
arrive as one Parquet row each (results.parquet, as a campaign's); every row's scenario is written as a
TOML (runs/<scenario>-<plant>-<row>.toml) with the `hsv run` command that re-flies it. Writes
compare.json, compare.md and one PNG per (scenario, plant) into the run folder.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

from tomli_w import dumps

from fcs.runtime.process.files import write_atomic
from sim_bridge.tools.campaign.engine import Engine
from sim_bridge.tools.campaign.progress import Progress
from sim_bridge.tools.campaign.store import ResultStore
from sim_bridge.tools.cli.rundir import write_json
from sim_bridge.tools.compare.report import format_markdown, plot_comparison
from sim_bridge.tools.compare.run import ROWS, run_timed, scenario_tables
from sim_bridge.tools.scenario import scenario_from_dict

SCENARIOS = ("fig6", "fig7")
PLANTS = ("nominal", "paper-corner")


def compare_job(payload: dict) -> dict:
    """One comparison run on a worker: the timed flight of payload["scenario"]."""
    sc = scenario_from_dict(payload["scenario"])
    m = run_timed(sc, payload["row"])
    m["plant_preset"] = payload["plant"]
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


def _flat_row(index: int, m: dict, label: str) -> dict:
    """A results-table row: scalars as they are, {median_us, ...} as estimator_loop.median_us, lists as JSON."""
    row = {"run": index, "label": label}
    for k, v in m.items():
        if k.startswith("_"):
            continue
        if isinstance(v, dict):
            row.update({f"{k}.{kk}": vv for kk, vv in v.items()})
        elif isinstance(v, (list, tuple)):
            row[k] = json.dumps(v)
        else:
            row[k] = v
    return row


def run_comparison(out_dir: str | Path, sensors: str = "ideal", duration_s: float | None = None,
                   workers: int = 2, seed: int = 1, rows=None, scenarios=SCENARIOS,
                   plants=PLANTS, scheduler: str | None = None) -> dict:
    """Run the comparison, write compare.json / compare.md / PNGs / results.parquet / runs/*.toml into
    out_dir; returns the summary."""
    out_dir = Path(out_dir)
    todo = jobs(sensors, duration_s, seed, rows, scenarios, plants)
    tables = _checked_tables(todo)                 # every scenario checked before spending minutes
    refly = _write_run_files(out_dir, tables)
    order = [(s, p, r) for s in scenarios for p in plants for r in (rows or ROWS)]
    workers = max(1, min(int(workers), os.cpu_count() or 1, len(todo)))
    results, workers, wall = _fly(out_dir, todo, tables, order, scheduler, workers)
    for m in results:
        m["toml"], m["command"] = refly[(m["scenario"], m["plant_preset"], m["row"])]
    plots = _plot_groups(out_dir, results, scenarios, plants, sensors)
    table = [{k: v for k, v in m.items() if not k.startswith("_")} for m in results]
    summary = {"sensors": sensors, "duration_s": duration_s, "seed": seed, "workers": workers,
               "engine": f"Dask scheduler {scheduler}" if scheduler else "embedded Dask LocalCluster",
               "wall_s": round(wall, 1), "runs": len(table), "rows": table, "plots": plots,
               "results": "results.parquet"}
    write_json(out_dir / "compare.json", summary)
    md = format_markdown(table, sensors, wall, workers)
    write_atomic(out_dir / "compare.md", md)
    return summary


def _checked_tables(todo: list[tuple]) -> dict:
    """(scenario, plant, row) -> the run's scenario tables, each checked as a scenario (ScenarioError)."""
    tables = {}
    for scenario, plant, row, sensors, duration_s, seed in todo:
        t = scenario_tables(scenario, plant, row, sensors, duration_s, seed)
        scenario_from_dict(t)
        tables[(scenario, plant, row)] = t
    return tables


def _write_run_files(out_dir: Path, tables: dict) -> dict:
    """runs/<scenario>-<plant>-<row>.toml for every run; (scenario, plant, row) -> (its path in out_dir,
    the `hsv run` command that re-flies it)."""
    runs_dir = out_dir / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    refly = {}
    for key, t in tables.items():
        path = runs_dir / f"{'-'.join(key).replace('+', '_')}.toml"
        write_atomic(path, dumps(t))
        refly[key] = (str(path.relative_to(out_dir)), f"hsv run --scenario {path.resolve()}")
    return refly


def _fly(out_dir: Path, todo: list[tuple], tables: dict, order: list[tuple], scheduler: str | None,
         workers: int) -> tuple[list[dict], int, float]:
    """Every run on the campaign engine, each result into results.parquet as it comes (progress.json);
    (the results in `order`, the engine's threads, the wall time [s])."""
    index = {key: i for i, key in enumerate(order)}
    store = ResultStore(out_dir)
    progress = Progress("compare-observers", len(todo), 0, out_dir / "progress.json")
    results: dict[int, dict] = {}

    def payloads():
        for s, p, r, *_ in todo:
            yield index[(s, p, r)], {"scenario": tables[(s, p, r)], "row": r, "plant": p}

    def on_result(i, m):
        results[i] = m
        store.write(_flat_row(i, m, "-".join(order[i])), None)
        progress.count(not m.get("diverged"), False)
        progress.update()

    def on_lost(i, exc):
        raise RuntimeError(f"comparison run {'-'.join(order[i])} could not be run: {exc}") from exc

    t0 = time.perf_counter()
    with Engine(scheduler, None if scheduler else workers) as eng:
        eng.wait_for_workers(1)
        eng.check_workers()
        workers = eng.threads()
        eng.map_unordered(compare_job, payloads(), on_result, on_lost, lambda: False, progress.update,
                          key_prefix="hsv-compare")
    wall = time.perf_counter() - t0
    progress.close()
    store.compact()
    return [results[i] for i in sorted(results)], workers, wall


def _plot_groups(out_dir: Path, results: list[dict], scenarios, plants, sensors: str) -> dict:
    """compare-<scenario>-<plant>.png for each pair; "scenario/plant" -> the file's name."""
    plots = {}
    for s in scenarios:
        for p in plants:
            group = [m for m in results if m["scenario"] == s and m["plant_preset"] == p]
            path = out_dir / f"compare-{s}-{p}.png"
            plot_comparison(group, f"{s} on the {p} plant, {sensors} sensors", path)
            plots[f"{s}/{p}"] = path.name
    return plots
