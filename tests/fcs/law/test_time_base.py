"""The law keeps the vehicle's time when it runs on EVERY tick with the newest sample it has (late,
lost, stale samples) and across missed cycles: estimators (sync / lag / fresh), DSC filters and
networks, command filters and PI (issue 11, item 5). Harness: tests/support/time_base_harness.py."""
import math

import numpy as np
import pytest

from fcs.law.config import load_config
from fcs.law.control.commands import CommandSchedule
from fcs.law.flight_computer import FlightComputer
from fcs.law.records import VALID_SMO
from hostile import trim_sample
from sim_bridge.tools.metrics import compute_metrics
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario
from time_base_harness import LATE, LOST, arrival_pattern, fly_every_tick

SCHED = CommandSchedule(altitude_steps=((0.0, 2000.0),))


def _sample(k, climb_fps=50.0):
    s = trim_sample(k)
    s.valid = VALID_SMO
    s.h_ft += climb_fps * k * 0.001          # a vehicle climbing at 50 ft/s
    s.elevator_applied_rad, s.throttle_applied = -0.006946, 0.176189
    return s


@pytest.mark.parametrize("name, over", [("fig6", {}), ("fig6", {"fcs": {"estimator": "ukf"}}), ("real-step", {})])
def test_every_tick_with_every_sample_on_time_is_bit_identical_to_the_inprocess_loop(name, over):
    sc = load_scenario(name, duration_s=3.0, **over)
    h, fc, _ = fly_every_tick(sc)
    ref = run_inprocess(sc).history
    for k in ref:
        assert np.array_equal(h[k], ref[k], equal_nan=True), k
    assert fc.stale_cycles == 0 and fc.late_samples == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig6", "fig7"])
def test_fig6_and_fig7_meet_their_inprocess_figures_with_late_and_lost_samples(name):
    sc = load_scenario(name)
    pattern = arrival_pattern(sc.n_steps, seed=7, late=0.04, lost=0.005)
    h, fc, diverged = fly_every_tick(sc, pattern)
    m = compute_metrics(h, sc, "every-tick", diverged)
    print(name, "late", int(np.sum(pattern == LATE)), "lost", int(np.sum(pattern == LOST)), "stale cycles",
          fc.stale_cycles, "late samples used", fc.late_samples, {k: v for k, v in m.items() if isinstance(v, float)})
    assert not diverged
    assert fc.stale_cycles > 2000 and fc.late_samples > 50
    assert m["gamma_est_rmse_deg"] <= 0.01                                  # as in process
    if name == "fig6":
        assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= 45.0
        assert abs(m["altitude_settling_time_s"] - 33.2) < 0.5              # in process: 33.2 s
    else:
        assert m["speed_settling_time_s"] is not None and m["speed_settling_time_s"] <= 12.0
        assert m["altitude_max_deviation_ft"] <= 50.0


def _states(fc):
    return (fc.est.h_ft, fc.est.gamma_rad, fc.est.theta_rad, fc.dsc.z2, fc.dsc.z3, fc.pi.integral, fc.h_filter.y,
            fc.cmd.elevator_rad)


def _compare(sc, tick, **kw):
    """States of the flight computer 5 ticks after `tick`, on-time run vs the run with `kw`."""
    got = {}

    def probe_for(tag):
        def probe(k, fc):
            if k == tick + 5:
                got[tag] = _states(fc)
        return probe
    fly_every_tick(sc, probe=probe_for("ref"))
    _, fc, _ = fly_every_tick(sc, probe=probe_for("test"), **kw)
    return got["ref"], got["test"], fc


@pytest.mark.parametrize("estimator", ["smo-nn", "smo-model", "ukf", "truth"])
def test_a_stale_cycle_keeps_every_block_on_the_vehicles_time(estimator):
    """Tick 1500's sample is lost: tick 1500 runs on sample 1499 again (stale); 5 ticks later every
    estimate, filter and the command are where an on-time computer has them."""
    sc = load_scenario("fig6", duration_s=1.6, fcs={"estimator": estimator},
                       sensors={"suite": "full" if estimator == "truth" else "air-data", "preset": "ideal"})
    pattern = np.zeros(sc.n_steps, dtype=int)
    pattern[1500] = LOST
    ref, test, fc = _compare(sc, 1500, pattern=pattern)
    assert fc.stale_cycles == 1
    h, g, th, z2, z3, integ, hf, dE = (abs(a - b) for a, b in zip(ref, test))
    assert h < 0.01 and g < 1e-7 and th < 2e-6                    # ft, rad, rad
    assert z2 < 5e-6 and z3 < 5e-5 and integ < 1e-5 and hf == 0.0
    assert dE < 2e-4                                               # rad (0.01 deg)


def test_a_missed_cycle_is_caught_up_by_every_block():
    """No cycle at tick 1500 (a slip): at tick 1501 the command filters, the PI, the DSC filters and
    networks and the observer advance over the missed step (only the held command differs)."""
    sc = load_scenario("fig6", duration_s=1.6)
    ref, test, fc = _compare(sc, 1500, skip_ticks={1500})
    h, g, th, z2, z3, integ, hf, dE = (abs(a - b) for a, b in zip(ref, test))
    assert hf == 0.0 and integ < 1e-9
    assert h < 0.01 and g < 1e-7 and th < 1e-6 and z2 < 1e-5 and z3 < 1e-4 and dE < 2e-3


def test_a_late_sample_is_compared_with_the_estimate_of_its_own_time():
    """Samples 1500 and 1501 are both late: tick 1501 uses sample 1500 (lag 1), which the UKF and the
    SMO take back along the estimate's rates (h climbs about 0.1 ft per tick here)."""
    for estimator in ("ukf", "smo-nn"):
        sc = load_scenario("fig6", duration_s=1.6, fcs={"estimator": estimator})
        pattern = np.zeros(sc.n_steps, dtype=int)
        pattern[1500] = pattern[1501] = LATE
        ref, test, fc = _compare(sc, 1501, pattern=pattern)
        assert fc.late_samples == 1 and fc.stale_cycles == 1
        assert abs(ref[0] - test[0]) < 0.01 and abs(ref[1] - test[1]) < 1e-6, estimator
