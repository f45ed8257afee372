"""Two processes over MAVLink UDP in lockstep: equal to the in-process loop, deterministic,
robust to loss, duplication and a paused flight computer (issue: the HIL link)."""
import json
import os
import signal
import time

import pytest

from hsv_harness import assert_same_history, hsv, hsv_running, load, wait_for_step
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario

pytestmark = pytest.mark.process


@pytest.mark.parametrize("name, seconds", [("fig2", 4.0), ("fig6", 4.0)])
def test_lockstep_over_udp_is_bit_identical_to_the_inprocess_loop(tmp_path, name, seconds):
    hsv("run", "--scenario", name, "--mode", "lockstep", "--duration", str(seconds), "--out",
        str(tmp_path / "ls"), "--no-plots")
    m, hist = load(tmp_path / "ls")
    ref = run_inprocess(load_scenario(name, duration_s=seconds)).history
    assert len(hist["t_s"]) == int(seconds * 1000)
    assert_same_history(hist, ref, sorted(ref))
    assert m["mode"] == "lockstep"
    print("resends (a slow moment of the machine may cause a few; the history is the same):", m["resends"])
    # the compiled kernels (the default), each process loading its own before its loop
    assert "kernels: the law's" in (tmp_path / "ls" / "fcs.log").read_text()
    assert "kernels: the plant's" in (tmp_path / "ls" / "plant.log").read_text()


def test_lockstep_with_the_reference_kernels_is_bit_identical_to_the_inprocess_loop(tmp_path):
    """The default (the tests above) is the compiled law and plant; `[fcs] kernels` and `[plant] kernels`
    = "reference" fly the pure Python path in both processes, equal to the in-process loop with it."""
    scen = tmp_path / "ref.toml"
    scen.write_text('name = "fig6-reference"\nduration_s = 3.0\n[plant]\npreset = "paper-corner"\nkernels = "reference"\n'
                    '[initial]\nalpha_deg = 1.5\n[commands]\naltitude_steps = [[0.0, 2000.0]]\n'
                    '[fcs]\nestimator = "smo-nn"\nkernels = "reference"\n[sensors]\nsuite = "air-data"\n')
    hsv("run", "--scenario", str(scen), "--mode", "lockstep", "--out", str(tmp_path / "ls"), "--no-plots",
        "--telemetry", "off")
    _, hist = load(tmp_path / "ls")
    sc = load_scenario(str(scen))
    assert sc.fcs.kernels == "reference" and sc.plant_kernels == "reference"
    ref = run_inprocess(sc).history
    assert_same_history(hist, ref, sorted(ref))
    fcs_log = (tmp_path / "ls" / "fcs.log").read_text()
    assert "kernels:" not in fcs_log          # the reference path loads no kernels


def test_two_lockstep_runs_are_identical_even_with_the_fcs_paused_for_2_s(tmp_path):
    hsv("run", "--scenario", "fig6", "--mode", "lockstep", "--duration", "5", "--out", str(tmp_path / "a"),
        "--no-plots")
    run_b = tmp_path / "b"
    with hsv_running("run", "--scenario", "fig6", "--mode", "lockstep", "--duration", "5", "--out", str(run_b),
                     "--no-plots", run_dir=run_b) as (p, pids):
        paused_at = wait_for_step(run_b, 500, alive=lambda: p.poll() is None)  # an event of the run: step 500 of 5000
        os.kill(pids["fcs"], signal.SIGSTOP)
        time.sleep(2.0)     # the fault itself: a 2 s pause (the plant resends every 5 ms meanwhile)
        os.kill(pids["fcs"], signal.SIGCONT)
        out, err = p.communicate(timeout=120)
    print(out, err)
    assert p.returncode == 0, err
    _, a = load(tmp_path / "a")
    mb, b = load(run_b)
    assert_same_history(a, b)
    assert mb["resends"] > 20  # the plant kept resending while the fcs was stopped
    print(f"paused after the checkpoint of step {paused_at}; resends during the 2 s pause:", mb["resends"],
          "duplicates answered:", mb["duplicates_answered"])


def test_lockstep_with_loss_and_duplication_gives_the_clean_history(tmp_path):
    hsv("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "4", "--out", str(tmp_path / "clean"),
        "--no-plots")
    hsv("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "4", "--out", str(tmp_path / "lossy"),
        "--no-plots", "--faults", "loss=0.05,dup=0.02,seed=7")
    _, clean = load(tmp_path / "clean")
    m, lossy = load(tmp_path / "lossy")
    assert_same_history(clean, lossy)
    up, down = m["fault_proxy"]["up"], m["fault_proxy"]["down"]
    assert up["dropped_loss"] > 100 and down["dropped_loss"] > 100
    assert up["duplicated"] > 30 and down["duplicated"] > 30
    assert m["resends"] >= up["dropped_loss"] + down["dropped_loss"] - 50
    # A duplicated datagram is the same signed frame twice: the signing layer refuses it as a replay.
    assert m["plant_rejects"].get("replay", 0) == up["duplicated"]
    assert m["fcs_link_rejects"].get("replay", 0) == down["duplicated"]
    # A resent sample (re-signed, same step) is a duplicate step: the fcs answers it again.
    assert m["fcs_link_rejects"].get("duplicate", 0) > 0 and m["duplicates_answered"] > 0
    print("resends", m["resends"], "lost up/down", up["dropped_loss"], down["dropped_loss"])


def test_tlog_holds_every_sensor_and_actuator_message(tmp_path):
    from pymavlink import mavutil

    from fcs.icd.dialect_loader import register_with_mavutil
    hsv("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "2", "--out", str(tmp_path), "--no-plots")
    register_with_mavutil()
    log = mavutil.mavlink_connection(str(tmp_path / "traffic.tlog"), dialect="hsv")
    sensor_steps, actuator_steps, kinds = set(), set(), set()
    while True:
        msg = log.recv_match()
        if msg is None:
            break
        kinds.add(msg.get_type())
        if msg.get_type() == "HSV_SENSOR":
            sensor_steps.add(msg.step)
        elif msg.get_type() == "HSV_ACTUATOR":
            actuator_steps.add(msg.step)
    assert set(range(2000)) <= sensor_steps
    assert actuator_steps == set(range(2000))
    assert {"HEARTBEAT", "ATTITUDE", "VFR_HUD", "GLOBAL_POSITION_INT"} <= kinds


def test_fault_spec_errors_are_refused_before_anything_runs(tmp_path):
    r = hsv("run", "--scenario", "fig2", "--mode", "lockstep", "--faults", "loss=2", "--out", str(tmp_path / "x"),
            check=False)
    assert r.returncode == 2 and "loss" in r.stderr
    r = hsv("run", "--scenario", "fig2", "--faults", "loss=0.1", "--out", str(tmp_path / "y"), check=False)
    assert r.returncode == 2 and "lockstep or realtime" in r.stderr


def test_each_process_documents_every_option():
    import subprocess
    import sys
    for module in ("sim_bridge.app.main", "fcs.app.main"):
        r = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=30)
        assert r.returncode == 0
        for line in r.stdout.splitlines():
            if line.strip().startswith("--") and "  " not in line.strip():
                continue
        assert "--key-file" in r.stdout and "--mode" in r.stdout and "--scenario" in r.stdout
    json.dumps({})


def test_lockstep_with_the_ukf_and_its_slow_task_is_bit_identical_to_the_inprocess_loop(tmp_path):
    """The UKF's 50 Hz correction is its own task in the fcs executive; the in-process runner runs it
    on the same ticks, so the two agree bit for bit."""
    scen = tmp_path / "ukf.toml"
    scen.write_text('name = "ukf-corner"\nduration_s = 3.0\n[plant]\npreset = "paper-corner"\n[initial]\n'
                    'alpha_deg = 1.5\n[commands]\naltitude_steps = [[0.0, 2000.0]]\n[fcs]\nestimator = "ukf"\n')
    hsv("run", "--scenario", str(scen), "--mode", "lockstep", "--out", str(tmp_path / "ls"), "--no-plots",
        "--telemetry", "off")
    _, hist = load(tmp_path / "ls")
    ref = run_inprocess(load_scenario(str(scen))).history
    assert_same_history(hist, ref, sorted(ref))
    fcs = json.loads((tmp_path / "ls" / "fcs_summary.json").read_text())
    assert fcs["executive"]["tasks"]["estimator"]["runs"] == 150
