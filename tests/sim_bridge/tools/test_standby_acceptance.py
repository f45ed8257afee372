"""Acceptance of the standby arbiter that tolerates the machine's stalls (issue 20), with another process
keeping one of the two cores busy the whole time (`make acceptance`: minutes of real time).

- a 10-minute real-time fig2 run with a standby: no switch-over at all (the arbiter's figures printed:
  the active lane's command gaps and the largest silence the plant counted, docs/standby.md);
- the link outage to the primary (test_standby.py's run) 10 times in a row: each time lane B takes
  over, its commands are never refused, lane A comes back as the standby;
- SIGKILL of the primary 5 times: the standby's first command applied at most 50 ms after the
  primary's last (the spec itself, no margin: here the figure is the acceptance).
The loops run under SCHED_FIFO and sleep between their cycles (hsv_harness.RT_SCHED).
"""
from __future__ import annotations

import json
import os
import signal

import pytest

from busy_core import busy_core
from hsv_harness import RT_SCHED, hsv
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario
from standby_checks import DURATION_S, check_takeover, fault_run, fly_link_outage, summary

pytestmark = [pytest.mark.process, pytest.mark.slow, pytest.mark.realtime, pytest.mark.acceptance]
TAKEOVER_SPEC_MS = 50.0


@pytest.fixture(scope="module")
def reference():
    return run_inprocess(load_scenario("fig2", duration_s=DURATION_S)).history


def test_ten_minutes_of_real_time_with_a_standby_and_one_core_busy_have_no_switch_over(tmp_path):
    with busy_core():
        hsv("run", "--scenario", "fig2", "--mode", "realtime", "--duration", "600", "--standby", "--no-plots",
            "--telemetry", "off", *RT_SCHED, "--out", str(tmp_path), timeout=900)
    lanes = summary(tmp_path, "plant_summary.json")["lanes"]
    print(json.dumps({k: lanes[k] for k in ("switch_overs", "command_gaps_ms", "max_awake_silence_ms",
                                            "silences_not_covered", "commands_applied",
                                            "commands_refused_not_active")}))
    assert lanes["switch_overs"] == 0, lanes["switches"]
    assert lanes["commands_refused_not_active"] == {"A": 0, "B": 0}


@pytest.mark.parametrize("attempt", range(10))
def test_the_link_outage_to_the_primary_passes_every_time_with_one_core_busy(tmp_path, reference, attempt):
    with busy_core():
        sw = fly_link_outage(tmp_path, reference)
    print(f"attempt {attempt + 1}/10: takeover gap {sw['takeover_gap_ms']:.1f} ms after {sw['silence_ms']:.1f} ms")


@pytest.mark.parametrize("attempt", range(5))
def test_the_takeover_after_sigkill_is_within_50_ms_with_one_core_busy(tmp_path, reference, attempt):
    with busy_core():
        lane, step = fault_run(tmp_path, lambda pid, pids: os.kill(pid, signal.SIGKILL))
    sw = check_takeover(tmp_path, lane, step, reference)
    assert sw["takeover_gap_ms"] <= TAKEOVER_SPEC_MS
