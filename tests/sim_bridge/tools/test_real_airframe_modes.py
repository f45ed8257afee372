"""The real airframe in every mode: `real-step` (realistic sensors and actuators, UKF, limit-aware law)
flown by the two processes in lockstep is bit-identical to the in-process loop, so the datasheet,
its UKF tuning and the actuator figures reach the flight computer process as they do in process;
`hsv scenarios` lists the set."""
import dataclasses

import numpy as np
import pytest

from hsv_harness import assert_same_history, hsv, load
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario


@pytest.mark.process
def test_real_step_in_lockstep_is_bit_identical_to_the_inprocess_loop(tmp_path):
    seconds = 2.5
    hsv("run", "--scenario", "real-step", "--mode", "lockstep", "--duration", str(seconds), "--out",
        str(tmp_path / "ls"), "--no-plots", "--telemetry", "off")
    m, hist = load(tmp_path / "ls")
    sc = load_scenario("real-step", duration_s=seconds)
    ref = run_inprocess(sc).history
    assert_same_history(hist, ref, sorted(ref))
    assert m["sensor_preset"] == "realistic"
    # the same run with the flight computer's ideal datasheet (the ideal-sensor UKF tuning) differs
    fcs_ideal = dataclasses.replace(sc.fcs, datasheet=type(sc.fcs.datasheet)())
    ideal = dataclasses.replace(sc, mission=dataclasses.replace(sc.mission, fcs=fcs_ideal))
    other = run_inprocess(ideal).history
    assert not np.array_equal(other["alpha_est_rad"], ref["alpha_est_rad"])
    # the applied position came back over the wire (float32) from the plant's servo
    assert np.max(np.abs(hist["elevator_applied_rad"][1:] - hist["elevator_rad"][:-1])) > 1e-4


@pytest.mark.process
def test_hsv_scenarios_lists_the_real_airframe_set():
    r = hsv("scenarios")
    names = [line.split()[0] for line in r.stdout.splitlines() if line.strip()]
    assert names[:6] == ["fig2", "fig3", "fig4", "fig5", "fig6", "fig7"]
    assert "real-step" in names and "real-descend" in names
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("real-step"))
    assert "realistic" in line and "ukf" in line
