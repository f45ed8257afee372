"""Limit-aware control (issue 11, item 3): the command within the actuator's limits, no windup of the
networks while the elevator saturates (compensated errors), no start-up transient, no chatter; and
the blocks it is made of (limited command filter, elevator limiter, compensation, PI limits)."""
import math

import numpy as np
import pytest

from airframe_campaign import elevator_figures
from block_steps import dsc_step, limit, pi_step
from fcs.law.config import DSCConfig, PIConfig
from fcs.law.control.dsc_limited import LimitAwareDSC
from fcs.law.control.limited_filter import ElevatorLimiter, LimitedFilter
from fcs.law.control.pi_speed import PISpeedController
from fcs.law.flight_computer import G1_NOMINAL, G3_NOMINAL
from sim_bridge.tools.closed_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario

DEG = math.pi / 180.0
TRIM_DE = -0.006946
F32 = 1e-7          # the float32 wire's relative rounding


def real_step(duration_s, seed=1, actuators=None, fcs=None):
    return load_scenario("real-step", duration_s=duration_s,
                         sensors={"suite": "air-data", "preset": "realistic", "seed": seed},
                         actuators=actuators or {"preset": "realistic"}, fcs={"estimator": "ukf", **(fcs or {})})


@pytest.mark.slow  # a closed-loop flight in process (2-6 s)
@pytest.mark.parametrize("law", ["limit-aware", "paper"])
def test_the_command_never_leaves_the_actuator_limits(law):
    """A +-1 deg elevator (the 2000 ft climb needs about 1.2 deg): both laws' commands stay within
    +-1 deg and 60 deg/s, the throttle within [0, 1]."""
    sc = real_step(10.0, actuators={"preset": "realistic", "elevator_limit_deg": 1.0}, fcs={"dsc": {"law": law}})
    assert sc.fcs.actuators.elevator_limit_rad == pytest.approx(1.0 * DEG)
    h = run_inprocess(sc).history
    dE = h["elevator_rad"]
    assert np.max(np.abs(dE)) <= 1.0 * DEG * (1 + F32)
    assert np.max(np.abs(dE)) > 0.999 * DEG                              # it does saturate
    assert np.max(np.abs(np.diff(dE))) <= 60 * DEG * sc.dt_s * (1 + 1e-5)
    assert 0.0 <= np.min(h["throttle"]) and np.max(h["throttle"]) <= 1.0


@pytest.mark.slow  # a closed-loop flight in process (2-6 s)
def test_compensated_errors_keep_the_networks_from_winding_up_while_the_elevator_saturates():
    """Same +-1 deg elevator: with the compensated errors v_i = S_i - xi_i in the update laws the
    networks stay near their trim size and the law's own elevator u0 within a few degrees; with S_i
    (compensate = false) g3^-1 f3 winds up, u0 runs away to tens of degrees and the loop is lost."""
    out = {}
    for comp in (True, False):
        worst = [0.0, 0.0]

        def after(k, plant, fc):
            worst[0] = max(worst[0], fc.dsc.gf3.weight_norm())
            worst[1] = max(worst[1], abs(fc.dsc.u0))
        sc = real_step(6.0, actuators={"preset": "realistic", "elevator_limit_deg": 1.0},
                       fcs={"dsc": {"cf": {"compensate": comp}}})
        r = run_inprocess(sc, after_step=after)
        out[comp] = (worst[0], math.degrees(worst[1]), r.diverged)
    print("gf3 weight norm, max |u0| [deg], diverged:", out)
    assert out[True][0] < 0.1 and out[True][1] < 10.0 and not out[True][2]
    assert out[False][0] > 1.0 and out[False][1] > 50.0


def test_no_start_up_transient():
    """Realistic sensors, UKF converging from a 1.5 deg alpha error: the first second commands the trim
    elevator plus a few degrees (the paper's law with the ideal-sensor tuning: thousands)."""
    for seed in (1, 2, 3):
        h = run_inprocess(real_step(1.5, seed=seed)).history
        first = h["t_s"] < 1.0
        excursion = math.degrees(np.max(np.abs(h["elevator_rad"][first] - TRIM_DE)))
        print("seed", seed, "first-second |dE - trim| max [deg]:", round(excursion, 2))
        assert excursion <= 5.0


@pytest.mark.slow  # a closed-loop flight in process (2-6 s)
def test_noise_does_not_chatter_the_elevator():
    """After 10 s the commanded elevator's RMS rate is a few deg/s with most of its variance below 2 Hz;
    the paper's 5 ms filters (38), (42) on the same estimates pass more of the noise."""
    figs = {}
    for law in ("limit-aware", "paper"):
        h = run_inprocess(real_step(15.0, fcs={"dsc": {"law": law}})).history
        figs[law] = elevator_figures(h["t_s"], h["elevator_rad"], 0.001)
    print(figs)
    assert figs["limit-aware"]["rms_rate_degps"] <= 5.0
    assert figs["limit-aware"]["hf_share"] < 0.3
    assert figs["limit-aware"]["rms_rate_degps"] < 0.8 * figs["paper"]["rms_rate_degps"]


def test_the_limited_filter_is_second_order_and_respects_its_limits():
    f = LimitedFilter(15.0, 1.0, 0.001)
    f.reset(0.0)
    ys = []
    for _ in range(2000):
        f.advance(1.0)
        ys.append(f.x)
    t = np.arange(1, 2001) * 0.001
    exact = 1 - np.exp(-15 * t) * (1 + 15 * t)          # critically damped, wn = 15
    assert np.max(np.abs(np.array(ys) - exact)) < 0.01
    g = LimitedFilter(15.0, 1.0, 0.001, magnitude=0.5, rate=0.2)
    g.reset(0.0)
    rates = []
    for _ in range(5000):
        g.advance(3.0)
        rates.append(g.x_dot)
    assert max(rates) <= 0.2 and g.x == pytest.approx(0.5, abs=1e-3)


def test_the_elevator_limiter_holds_position_and_rate():
    lim = ElevatorLimiter(30 * DEG, 60 * DEG, 0.001, TRIM_DE)
    assert limit(lim, 1.0) == pytest.approx(TRIM_DE + 0.06 * DEG)
    for _ in range(2000):
        u = limit(lim, 1.0)
    assert u == 30 * DEG
    assert limit(lim, -1.0, n_elapsed=3) == pytest.approx(30 * DEG - 0.18 * DEG)
    free = ElevatorLimiter(math.inf, math.inf, 0.001, 0.0)
    assert limit(free, 2.5) == 2.5


def test_the_compensating_signal_absorbs_the_limit_and_decays_afterwards():
    dsc = LimitAwareDSC(DSCConfig(), 0.001, TRIM_DE, G1_NOMINAL, G3_NOMINAL)
    for k in range(500):
        u0 = dsc.output(0.0, 0.0312, 0.0, 15060.0, 0.0, 0.0)
        dsc.advance(u0 - 0.01, adapt=False)           # the elevator 0.01 rad short of the law's
    held = dsc.xi3
    assert held == pytest.approx(-0.01 / DSCConfig().alpha3, rel=0.05)   # xi3 -> g3 e / (alpha3 g3)
    for k in range(500):
        dsc_step(dsc, 0.0, 0.0312, 0.0, 15060.0, 0.0, 0.0, adapt=False)
    rate = DSCConfig().alpha3 * G3_NOMINAL
    assert abs(dsc.xi3) == pytest.approx(abs(held) * math.exp(-rate * 0.5), rel=0.05)


def test_the_pi_respects_the_throttle_actuator_and_does_not_wind_up():
    pi = PISpeedController(PIConfig(), 0.176189, actuator_min=0.0, actuator_max=1.0)
    for _ in range(5000):
        u = pi_step(pi, 15160.0, 15060.0, 0.001)            # 100 ft/s short for 5 s
    assert u == 1.0 and pi.saturated and pi.integral < 1.0
    assert pi_step(pi, 15060.0, 15060.0, 0.001) < 1.0        # back within the range at once


def test_a_warm_restart_keeps_the_compensation_and_skips_the_start_up_fade(tmp_path):
    from fcs.app.checkpoint import read_checkpoint, write_checkpoint
    from fcs.law.flight_computer import FlightComputer
    sc = real_step(1.0)
    captured = {}

    def after(k, plant, fc):
        if k == 800:
            captured["state"] = fc.state()
            captured["xi"] = (fc.dsc.xi1, fc.dsc.xi2, fc.dsc.xi3)
    run_inprocess(sc, after_step=after)
    write_checkpoint(tmp_path / "c.bin", captured["state"], {"mission": sc.name, "estimator": "ukf", "step": 800})
    state, _ = read_checkpoint(tmp_path / "c.bin")
    fc = FlightComputer(sc.fcs, sc.schedule)
    fc.set_state(state)
    assert (fc.dsc.xi1, fc.dsc.xi2, fc.dsc.xi3) == captured["xi"] and captured["xi"] != (0.0, 0.0, 0.0)
    assert fc._run_steps == fc._startup_steps          # the transfer fades from the applied position
