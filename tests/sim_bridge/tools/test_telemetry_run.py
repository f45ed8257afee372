"""Telemetry of a real run (both processes) read back from the run's .rrd (issue: telemetry)."""
import pytest
import json
import os
import signal
import time

import numpy as np

from fcs.icd.telemetry import fcs_schema, plant_schema
from sim_bridge.tools.telemetry.readback import read_rrd
from hsv_harness import RT_SCHED, hsv, hsv_running, wait_for_step

pytestmark = pytest.mark.process


def test_lockstep_run_records_every_entity_at_the_telemetry_rate(tmp_path):
    hsv("run", "--scenario", "fig6", "--mode", "lockstep", "--duration", "5", "--out", str(tmp_path), "--no-plots")
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["telemetry"]["run_rrd"], m["telemetry"]
    rrd = read_rrd(tmp_path / "run.rrd")
    ids = {rid for _, rid in rrd.recordings}
    assert len(ids) == 1, rrd.recordings  # both processes in one recording
    documented = list(plant_schema().paths) + list(fcs_schema(('gf1', 'g1', 'gf3', 'g3', 'qc', 'gammac')).paths) + [
        "/observer_error/gamma_deg", "/observer_error/alpha_deg"]
    missing = [p for p in documented if p not in rrd.entities or rrd.entities[p].n_rows == 0]
    assert not missing, missing
    for path in documented[:-2]:
        assert rrd.entities[path].n_rows == 500, (path, rrd.entities[path].n_rows)  # 5 s at 100 Hz
    truth, est = rrd.entities["/vehicle/state/gamma_deg"], rrd.entities["/fcs/estimate/gamma_deg"]
    assert np.array_equal(truth.sim_time_ns, est.sim_time_ns)
    assert np.max(np.abs(truth.values - est.values)) < 0.05
    assert rrd.has_blueprint
    assert any(v.view_class == "TextLog" for v in rrd.blueprint_views)
    events = rrd.entities["/events"]
    assert any("altitude command step" in t for t in events.texts)
    assert any("flight computer connected" in t for t in events.texts)
    assert rrd.entities["/telemetry/dropped_rows"].values[-1] == 0


def test_unreachable_connect_url_does_not_block_the_run(tmp_path):
    t0 = time.monotonic()
    hsv("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "3", "--out", str(tmp_path), "--no-plots",
        "--connect", "rerun+http://127.0.0.1:9/proxy")
    wall = time.monotonic() - t0
    m = json.loads((tmp_path / "metrics.json").read_text())
    problems = m["telemetry"]["plant_problems"] + m["telemetry"]["fcs_problems"]
    assert len([p for p in m["telemetry"]["fcs_problems"] if "127.0.0.1:9" in p]) == 1
    assert problems
    rrd = read_rrd(tmp_path / "run.rrd")
    assert rrd.entities["/vehicle/state/h_ft"].n_rows == 300
    assert rrd.entities["/fcs/cmd/elevator_deg"].n_rows == 300
    print(f"run with an unreachable viewer URL took {wall:.1f} s; problems reported: {problems}")


def test_sigkilled_fcs_leaves_a_readable_recording_up_to_the_kill(tmp_path):
    # 8 s: the kill comes at 3.5 s of flight; the plant then flies on alone (its failsafe) to the end
    with hsv_running("run", "--scenario", "fig2", "--mode", "realtime", "--duration", "8", "--out", str(tmp_path),
                     "--no-plots", "--keep-parts", *RT_SCHED, run_dir=tmp_path) as (p, pids):
        wait_for_step(tmp_path, 3500, alive=lambda: p.poll() is None)   # 3.5 s of flight, whatever the machine
        os.kill(pids["fcs"], signal.SIGKILL)
        t_kill = time.time_ns()
        out, err = p.communicate(timeout=120)
    rrd = read_rrd(tmp_path / "fcs.rrd")
    ent = rrd.entities["/fcs/cmd/elevator_deg"]
    assert ent.n_rows > 100
    last_wall = int(ent.wall_time_ns.max())
    gap_s = (t_kill - last_wall) / 1e9
    print(f"last fcs row {gap_s:.3f} s before the kill; {ent.n_rows} rows; footer {rrd.has_footer}")
    assert 0 <= gap_s < 0.5
    assert np.all(np.diff(ent.sim_time_ns) > 0)
