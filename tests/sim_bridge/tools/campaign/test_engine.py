"""`hsv campaign` on real Dask clusters (embedded LocalCluster and `dask scheduler` + `dask worker`
processes started here on 127.0.0.1): the results table is the same bit for bit whatever the number
of workers, on an existing cluster, after a worker is SIGKILLed mid-campaign, and after a SIGINT plus
--resume; the worst run re-flies with the printed command to the same metrics; lockstep campaigns
(two processes over MAVLink per run) give the in-process table. Short flights (3 s) keep it quick.
"""
import json
import os
import shlex
import signal
import subprocess
import sys

import numpy as np
import pytest

from campaign_harness import (RUN_ENV_COLUMNS, assert_tables_identical, campaign, campaign_background, dask_cluster,
                              histories, progress_done, read_json, results, wait_until, write_spec)

pytestmark = [pytest.mark.slow, pytest.mark.process]

RUNS = 40


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    return write_spec(tmp_path_factory.mktemp("spec") / "t40.toml", runs=RUNS)


@pytest.fixture(scope="module")
def reference(spec, tmp_path_factory):
    """The campaign on a 1-worker embedded cluster: the reference table."""
    out = tmp_path_factory.mktemp("ref") / "c"
    campaign(str(spec), "--out", str(out), "--workers", "1")
    return out


def test_one_worker_table_has_one_row_a_run_with_every_column(reference):
    t = results(reference)
    assert t.column("run").to_pylist() == list(range(RUNS))
    for col in ("seed", "plant.dm", "plant.dCMa", "initial.alpha_deg", "commands.altitude_steps[0][1]",
                "altitude_step_sign", "fcs.estimator", "sensors.seed", "altitude_settling_time_s",
                "elevator_max_abs_deg", "elevator_rate_rms_degps", "pass_elevator_max_abs_deg", "pass_diverged",
                "pass", "error", "wall_s", "worker"):
        assert col in t.column_names, col
    assert set(t.column("fcs.estimator").to_pylist()) == {"smo-nn", "smo-model"}
    assert set(t.column("altitude_step_sign").to_pylist()) == {-1, 1}
    assert all(e is None for e in t.column("error").to_pylist())
    assert len(set(t.column("worker_pid").to_pylist())) == 1
    h = histories(reference)
    assert h.column("run").to_pylist() == list(range(RUNS))
    assert all(len(x) == 60 for x in h.column("h_ft").to_pylist())  # 3 s at 20 Hz
    assert not list((reference / "parts").iterdir())                 # compacted


def test_two_workers_give_the_same_table_bit_for_bit(spec, reference, tmp_path):
    out = tmp_path / "c"
    campaign(str(spec), "--out", str(out), "--workers", "2")
    t = results(out)
    assert len(set(t.column("worker_pid").to_pylist())) == 2        # both workers flew runs
    assert_tables_identical(results(reference), t)
    assert_tables_identical(histories(reference), histories(out))


def test_an_existing_cluster_gives_the_same_table(spec, reference, tmp_path):
    with dask_cluster(tmp_path, n_workers=2) as address:
        out = tmp_path / "c"
        r = campaign(str(spec), "--out", str(out), "--scheduler", address)
        assert address in r.stdout
        cl = json.loads((out / "cluster.json").read_text())
        assert cl["embedded"] is False and len(cl["workers"]) == 2
    assert_tables_identical(results(reference), results(out))


def test_a_worker_killed_mid_campaign_costs_a_retry_never_a_row(spec, reference, tmp_path):
    out = tmp_path / "c"
    p = campaign_background(str(spec), "--out", str(out), "--workers", "2")
    try:
        cl = wait_until(lambda: read_json(out / "cluster.json"), 120, "cluster.json", p)
        wait_until(lambda: progress_done(out) >= 8, 120, "8 runs done", p)
        victim = sorted(cl["workers"].values())[0]
        os.kill(victim, signal.SIGKILL)
        _, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err[-2000:]
    t = results(out)
    runs = t.column("run").to_pylist()
    assert runs == list(range(RUNS))                                 # every row, exactly once
    assert_tables_identical(results(reference), t)
    pids = set(t.column("worker_pid").to_pylist())
    assert victim in pids and len(pids) >= 2
    timing = json.loads((out / "report.json").read_text())["campaign"]["timing"]
    assert timing["workers_departed"] == 1 and timing["workers_seen"] >= 2   # it died while the campaign ran
    assert "1 worker(s) left during the campaign" in err


def test_sigint_keeps_the_finished_runs_and_resume_completes_the_same_table(spec, reference, tmp_path):
    out = tmp_path / "c"
    p = campaign_background(str(spec), "--out", str(out), "--workers", "2")
    try:
        wait_until(lambda: progress_done(out) >= RUNS // 4, 120, "a quarter of the runs", p)
        os.killpg(p.pid, signal.SIGINT)          # what Ctrl-C at a terminal sends: the whole group
        stdout, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err[-2000:]
    assert "--resume" in stdout
    part = results(out)
    kept = part.column("run").to_pylist()
    assert len(kept) == len(set(kept)) and RUNS // 4 <= len(kept) < RUNS
    assert_tables_identical(results(reference), part, rows=kept)    # finished runs, exactly as uninterrupted
    rep = json.loads((out / "report.json").read_text())
    assert rep["campaign"]["complete"] is False and rep["campaign"]["done"] == len(kept)
    r = campaign("--resume", str(out), "--workers", "2")
    assert f"{RUNS - len(kept)} runs to fly ({len(kept)} already done)" in r.stdout
    assert_tables_identical(results(reference), results(out))
    assert_tables_identical(histories(reference), histories(out))
    assert json.loads((out / "report.json").read_text())["campaign"]["complete"] is True


def test_the_worst_run_re_flies_with_the_printed_command_to_the_same_metrics(reference, tmp_path):
    from sim_bridge.tools.campaign.run_metrics import KNOWN_METRICS, extra_metrics
    rep = json.loads((reference / "report.json").read_text())
    worst = rep["worst"]["altitude_max_deviation_ft"][0]
    assert worst["passed"] is False and worst["command"].startswith("hsv run --scenario ")
    row = next(r for r in results(reference).to_pylist() if r["run"] == worst["run"])
    assert row["altitude_max_deviation_ft"] == worst["value"] == max(
        r["altitude_max_deviation_ft"] for r in results(reference).to_pylist())
    argv = shlex.split(worst["command"])
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", *argv[1:], "--out", str(tmp_path / "refly"),
                        "--no-plots"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "refly" / "metrics.json").read_text())
    with np.load(tmp_path / "refly" / "history.npz") as z:
        hist = {k: z[k] for k in z.files}
    m.update(extra_metrics(hist, 0.001, m["diverged"], 1.0))
    compared = [k for k in KNOWN_METRICS if k in m]
    assert len(compared) >= 20
    assert {k: m[k] for k in compared} == {k: row[k] for k in compared}


def test_report_has_pass_rates_with_intervals_worst_runs_and_plots(reference):
    rep = json.loads((reference / "report.json").read_text())
    t = results(reference).to_pylist()
    assert "Wilson" in rep["ci_method"]
    for c in rep["criteria"]:
        k = sum(1 for r in t if r[f"pass_{c['name']}"])
        assert c["passed"] == k and c["runs"] == RUNS
        lo, hi = c["ci95"]
        assert lo <= k / RUNS <= hi
    assert rep["overall"]["passed"] == sum(1 for r in t if r["pass"])
    worst = rep["worst"]["elevator_max_abs_deg"]
    assert len(worst) == 5
    values = [w["value"] for w in worst]
    assert values == sorted(values, reverse=True)
    for w in worst:
        assert (reference / w["toml"]).is_file()
    assert rep["worst"]["diverged"] == []                 # nothing diverged in 3 s: no "worst" to list
    assert len(rep["importance"]["pass_fail_map_axes"]) == 2
    md = (reference / "report.md").read_text()
    assert "95 % CI" in md and "hsv run --scenario" in md
    for png in ("envelopes.png", "settling.png", "pass_fail_map.png"):
        data = (reference / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000, png


def test_a_lockstep_campaign_gives_the_in_process_table(tmp_path):
    inproc = tmp_path / "in"
    lock = tmp_path / "ls"
    campaign(str(write_spec(tmp_path / "in.toml", runs=2, duration=1.0, name="ls2")), "--out", str(inproc),
             "--workers", "2")
    campaign(str(write_spec(tmp_path / "ls.toml", runs=2, duration=1.0, mode="lockstep", name="ls2")),
             "--out", str(lock), "--workers", "2", timeout=600)
    assert set(results(lock).column("mode").to_pylist()) == {"lockstep"}
    assert_tables_identical(results(inproc), results(lock), ignore=("mode", *RUN_ENV_COLUMNS))
