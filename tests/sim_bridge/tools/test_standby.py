"""Acceptance of the hot standby (issue 15, issue 20): `hsv run --standby`, the primary killed, stopped or
cut off. The gates and their margins: tests/support/standby_checks.py.
"""
from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from hsv_harness import assert_same_history, hsv, hsv_running, load, wait_for_step
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario
from standby_checks import DURATION_S, check_takeover, fault_run, fly_link_outage, summary

pytestmark = [pytest.mark.process, pytest.mark.slow, pytest.mark.realtime]


@pytest.fixture(scope="module")
def reference():
    """The run without a fault, in process: the altitude reference."""
    return run_inprocess(load_scenario("fig2", duration_s=DURATION_S)).history


def test_sigkill_of_the_primary_at_20_s_the_standby_takes_over_without_a_transient(tmp_path, reference):
    lane, step = fault_run(tmp_path, lambda pid, pids: os.kill(pid, signal.SIGKILL))
    sw = check_takeover(tmp_path, lane, step, reference)
    new = "fcs_b_summary.json" if sw["to"] == "B" else "fcs_summary.json"
    assert summary(tmp_path, new)["exit_reason"] == "done"


@pytest.mark.acceptance   # 40 s of real time; make test keeps the SIGKILL takeover and the lockstep kill
def test_sigstop_of_the_primary_for_2_s_it_comes_back_as_the_standby(tmp_path, reference):
    def pause(pid, _pids):
        os.kill(pid, signal.SIGSTOP)
        time.sleep(2.0)          # the fault itself: a 2 s hang
        os.kill(pid, signal.SIGCONT)
    lane, step = fault_run(tmp_path, pause)
    sw = check_takeover(tmp_path, lane, step, reference)
    stopped = summary(tmp_path, "fcs_summary.json" if lane == "A" else "fcs_b_summary.json")
    plant = summary(tmp_path, "plant_summary.json")
    # it came back (it ran to the end), as the standby: its first role change after the fault is to standby,
    # it took the active lane's state again (cross-channel syncs after its return), and the vehicle only came
    # back to it by a later switch-over, after the other lane's silence (never two commanders).
    assert stopped["exit_reason"] == "done"
    after = [r for r in stopped["role"]["role_changes"] if r["step"] >= sw["step"] - 200]
    assert after and after[0]["role"] == "standby", stopped["role"]
    assert stopped["lanes"]["sync_step"] > sw["step"] + 2000
    later = [s for s in plant["lanes"]["switches"] if s["step"] > sw["step"]]
    assert all(s["silence_ms"] > plant["lanes"]["switch_ms"] for s in later)
    print("stopped lane roles after the fault", after, "refused while not active",
          plant["lanes"]["commands_refused_not_active"])


@pytest.mark.acceptance   # 40 s of real time; its 10-in-a-row twin: test_standby_acceptance.py
def test_link_outage_to_the_primary_only_the_standby_takes_over(tmp_path, reference):
    """The fault proxy on lane A's link only: 1.5 s of outage from t = 20 s (both directions)."""
    fly_link_outage(tmp_path, reference)


def test_lockstep_sigkill_of_the_primary_gives_the_history_of_a_run_without_the_kill(tmp_path):
    args = ("--scenario", "fig6", "--mode", "lockstep", "--duration", "5", "--standby", "--no-plots",
            "--telemetry", "off", "--keep-parts")   # the plant's own history names the plant's channels
    hsv("run", *args, "--out", str(tmp_path / "a"))
    run_b = tmp_path / "b"
    with hsv_running("run", *args, "--out", str(run_b), run_dir=run_b) as (p, pids):
        killed_after = wait_for_step(run_b, 1500, alive=lambda: p.poll() is None)
        os.kill(pids["fcs"], signal.SIGKILL)
        out, err = p.communicate(timeout=120)
    print(out[-2000:], err[-1000:])
    _, a = load(tmp_path / "a")
    _, b = load(run_b)
    plant_keys = sorted(np.load(run_b / "plant_history.npz").files)
    assert_same_history(a, b, plant_keys)
    # Lockstep: whichever lane the plant applied at a step, the history is the same: the lanes are bit-identical.
    lanes = summary(run_b, "plant_summary.json")["lanes"]
    assert lanes["active_at_end"] == "B" and lanes["switch_overs"] >= 1
    assert summary(run_b, "fcs_b_summary.json")["exit_reason"] == "done"
    print(f"killed after the checkpoint of step {killed_after}; switch-overs {lanes['switches']}; "
          f"plant history identical to the run without the kill ({len(plant_keys)} channels)")
