"""Failsafes, warm restart and faults in real time (both processes at 1 kHz, seeded fault proxy)."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fcs.app.checkpoint import read_checkpoint
from fcs.runtime.telemetry.readback import read_rrd
from hsv_harness import hsv, hsv_running, load, wait_for_file
from sim_bridge.tools.metrics import compute_metrics
from sim_bridge.tools.closed_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario

pytestmark = [pytest.mark.realtime, pytest.mark.process]


def _summary(run, name):
    return json.loads((run / name).read_text())


def test_realtime_fig2_60_s_tracks_and_reports_rates_and_late_commands(tmp_path):
    hsv("run", "--scenario", "fig2", "--mode", "realtime", "--out", str(tmp_path), timeout=200)
    m, _ = load(tmp_path)
    assert not m["diverged"]
    assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= 40.0
    assert m["altitude_overshoot_ft"] <= 40.0 and abs(m["altitude_final_error_ft"]) <= 15.0
    assert m["speed_max_deviation_fps"] <= 1.0 and m["elevator_max_abs_deg"] <= 12.0
    assert abs(m["plant_achieved_rate_hz"] - 1000) < 20 and m["fcs_achieved_rate_hz"] > 900
    assert m["late_commands"] is not None
    print("rates plant/fcs", m["plant_achieved_rate_hz"], m["fcs_achieved_rate_hz"], "late commands",
          m["late_commands"], "missing at deadline", m["missing_at_deadline"])


def test_outage_of_half_a_second_trips_both_failsafes_and_control_resumes(tmp_path):
    hsv("run", "--scenario", "fig2", "--mode", "realtime", "--duration", "30", "--out", str(tmp_path),
        "--faults", "outage=20:0.5,seed=1", timeout=200)
    m, hist = load(tmp_path)
    plant, fcs = _summary(tmp_path, "plant_summary.json"), _summary(tmp_path, "fcs_summary.json")
    fs = plant["failsafe"]
    print("plant failsafe", fs, "fcs safe mode", fcs["safe_mode_entries"], fcs["safe_mode_entry_after_ms"])
    assert fs["hold_entries"] >= 1 and fs["trim_entries"] >= 1 and fs["state"] == "normal"
    assert fs["first_entry_after_silence_ms"] <= 2 * 50.0
    assert fcs["safe_mode_entries"] >= 1 and fcs["safe_mode_entry_after_ms"][0] <= 2 * 20.0
    t = hist["t_s"]
    resumed = np.isfinite(hist["fcs_elevator_rad"][(t > 21.0) & (t < 29.0)])
    assert resumed.mean() > 0.5  # control resumed (a noisy machine may miss some samples)
    ref = run_inprocess(load_scenario("fig2", duration_s=30.0)).history
    n = min(len(t), len(ref["h_ft"]))  # a real-time run may end a step short (its last interval slipped)
    t, hist, ref = t[:n], {"h_ft": hist["h_ft"][:n]}, {"h_ft": ref["h_ft"][:n]}
    before = np.max(np.abs(hist["h_ft"][(t > 15) & (t < 20)] - ref["h_ft"][(t > 15) & (t < 20)]))
    after = np.max(np.abs(hist["h_ft"][(t >= 20) & (t < 30)] - ref["h_ft"][(t >= 20) & (t < 30)]))
    print(f"altitude vs the in-process reference: before the outage {before:.1f} ft, after {after:.1f} ft")
    assert after - before <= 100.0
    assert not m["diverged"]


def test_sigkilled_fcs_resumes_from_its_checkpoint_without_an_elevator_kick(tmp_path):
    p = subprocess.Popen([sys.executable, "-m", "sim_bridge.tools.cli.main", "run", "--scenario", "fig2", "--mode",
                          "realtime", "--duration", "30", "--out", str(tmp_path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    resumed = None
    try:
        pids = wait_for_file(tmp_path / "pids.json")
        wait_for_file(tmp_path / "fcs.ready")
        argv = open(f"/proc/{pids['fcs']}/cmdline", "rb").read().split(b"\0")[:-1]
        time.sleep(20.0)
        os.kill(pids["fcs"], signal.SIGKILL)
        t_kill = time.monotonic()
        time.sleep(0.5)
        argv = [a.decode() for a in argv]
        ready = argv.index("--ready-file")
        argv[ready + 1] = str(tmp_path / "fcs-resumed.ready")
        with open(tmp_path / "fcs-resumed.log", "wb") as log:
            resumed = subprocess.Popen([sys.executable, *argv[1:], "--resume"], stdout=log, stderr=subprocess.STDOUT)
        restart_s = time.monotonic() - t_kill
        out, err = p.communicate(timeout=120)
        assert resumed.wait(30) == 0
    finally:
        for proc in (p, resumed):
            if proc is not None and proc.poll() is None:
                proc.kill()
    assert restart_s < 1.0
    plant = _summary(tmp_path, "plant_summary.json")
    fs = plant["failsafe"]
    assert fs["hold_entries"] >= 1 and fs["first_entry_after_silence_ms"] <= 2 * 50.0
    assert plant["peer_changes"] == 1 and not plant["diverged"]
    fres = _summary(tmp_path, "fcs_summary_resumed.json")
    with np.load(tmp_path / "plant_history.npz") as z:
        elev = z["elevator_rad"]
    with np.load(tmp_path / "fcs_history_resumed.npz") as z:
        k0 = int(np.argmax(np.isfinite(z["fcs_elevator_rad"])))
    kick_deg = np.degrees(np.max(np.abs(elev[k0:k0 + 1000] - elev[k0 - 1])))
    print(f"restarted after {restart_s:.2f} s; resumed from the checkpoint of step {fres['resumed_from_step']}, "
          f"took over at step {k0}; elevator kick {kick_deg:.2f} deg; plant failsafe {fs}")
    assert 0 < k0 - fres["resumed_from_step"] < 3000
    assert kick_deg <= 3.0
    # every log of the run stays readable
    from pymavlink import mavutil

    from fcs.icd.dialect_loader import register_with_mavutil
    register_with_mavutil()
    tlog = mavutil.mavlink_connection(str(tmp_path / "traffic.tlog"), dialect="hsv")
    n = 0
    while tlog.recv_match() is not None:
        n += 1
    assert n > 20000
    for rrd in ("fcs.rrd", "fcs-resumed.rrd", "plant.rrd", "run.rrd"):
        assert read_rrd(tmp_path / rrd).entities, rrd
    read_checkpoint(tmp_path / "fcs_checkpoint.bin")
    json.loads((tmp_path / "metrics.json").read_text())


@pytest.mark.parametrize("spec, settle_s", [("loss=0.05,dup=0.02,reorder=0.01,seed=2", 45.0),
                                            ("loss=0.20,seed=3", None)])
def test_realtime_fig2_through_a_lossy_link(tmp_path, spec, settle_s):
    hsv("run", "--scenario", "fig2", "--mode", "realtime", "--out", str(tmp_path), "--faults", spec, timeout=200)
    m, _ = load(tmp_path)
    print(spec, {k: m.get(k) for k in ("altitude_settling_time_s", "altitude_final_error_ft", "late_commands",
                                       "missing_at_deadline", "elevator_max_abs_deg")})
    assert not m["diverged"]
    if settle_s is not None:
        assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= settle_s
    else:  # degraded, and the degradation is reported
        up = m["fault_proxy"]["up"]
        assert m["missing_at_deadline"] > 0.1 * 60000 and up["dropped_loss"] > 0.15 * up["received"]


def test_sigint_to_hsv_run_stops_cleanly_and_keeps_every_log(tmp_path):
    with hsv_running("run", "--scenario", "fig6", "--mode", "realtime", "--duration", "30", "--out", str(tmp_path),
                     run_dir=tmp_path) as (p, _):
        time.sleep(3.0)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    print(out[-1500:], err[-800:])
    assert p.returncode == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["stopped_by"] == "SIGINT" and 1.0 < m["duration_s"] < 10.0
    for name in ("plant_summary.json", "fcs_summary.json"):
        assert _summary(tmp_path, name)["exit_reason"] == "stopped by SIGTERM"
    assert read_rrd(tmp_path / "run.rrd").entities["/vehicle/state/h_ft"].n_rows > 100
    assert (tmp_path / "traffic.tlog").stat().st_size > 10000


def test_sigterm_to_the_plant_alone_is_a_requested_stop(tmp_path):
    with hsv_running("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "60", "--out", str(tmp_path),
                     "--telemetry", "off", run_dir=tmp_path) as (p, pids):
        time.sleep(1.0)
        os.kill(pids["plant"], signal.SIGTERM)
        out, err = p.communicate(timeout=60)
    plant = _summary(tmp_path, "plant_summary.json")
    assert plant["exit_reason"] == "stopped by SIGTERM" and 0 < plant["steps"] < 60000
    sc = load_scenario("fig2")
    m, hist = load(tmp_path)
    assert compute_metrics(hist, sc, "lockstep", False)["steps"] == m["steps"]
    print("plant stopped after", plant["steps"], "steps; hsv exit", p.returncode)
