"""The flight computer's cycle: input check, safe mode, bumpless transfer, catch-up, checkpoints."""
import math

import numpy as np
import pytest

from fcs.app.checkpoint import read_checkpoint, write_checkpoint
from fcs.law.config import load_config
from fcs.law.control.commands import CommandSchedule
from fcs.law.flight_computer import FlightComputer
from fcs.law.records import VALID_SMO
from hostile import trim_sample

SCHED = CommandSchedule(altitude_steps=((0.0, 2000.0),))


def fc(estimator="smo-nn", **over):
    return FlightComputer(load_config({"estimator": estimator, **over}), SCHED)


def sample(k, **kw):
    s = trim_sample(k)
    s.valid = VALID_SMO | (s.valid if kw.pop("full", False) else 0)
    s.elevator_applied_rad, s.throttle_applied = -0.006946, 0.176189
    for name, v in kw.items():
        setattr(s, name, v)
    return s


def test_a_bad_sample_is_counted_and_the_last_command_is_held():
    f = fc()
    for k in range(10):
        f.step(sample(k), k)
    held = (f.cmd.elevator_rad, f.cmd.throttle)
    out = f.step(sample(10, h_ft=math.nan), 10)
    assert f.input_rejects == [1, 0, 0] and (out.elevator_rad, out.throttle) == held and out.step == 10
    f.step(sample(11, V_fps=1e6), 11)
    assert f.input_rejects == [1, 1, 0]


def test_safe_mode_freezes_adaptation_and_the_integrator():
    f = fc()
    for k in range(50):
        f.step(sample(k), k)
    f.enter_safe_mode()
    w = f.dsc.gf1.theta.copy()
    qc = f.estimator.obs.qc.theta.copy()
    integral = f.pi.integral
    for k in range(50, 80):  # samples still pass through the cycle in a bench test; nothing adapts
        f.step(sample(k, V_fps=15050.0), k)
    assert np.array_equal(w, f.dsc.gf1.theta) and np.array_equal(qc, f.estimator.obs.qc.theta)
    assert f.pi.integral == integral and f.cmd.mode == 1


def test_leaving_safe_mode_reseeds_h_and_q_keeps_the_angles_and_fades_in_from_the_applied_command():
    f = fc()
    for k in range(200):
        f.step(sample(k), k)
    f.enter_safe_mode()
    g, a = f.estimator.obs.gamma_hat, f.estimator.obs.alpha_hat
    back = sample(700, h_ft=110003.0, q_radps=0.001, elevator_applied_rad=-0.02, throttle_applied=0.3)
    f.leave_safe_mode(back)
    assert f.estimator.obs.h_hat == 110003.0 and f.estimator.obs.q_hat == 0.001
    assert (f.estimator.obs.gamma_hat, f.estimator.obs.alpha_hat) == (g, a)
    first = f.step(back, 700)
    assert abs(first.elevator_rad - (-0.02)) < 0.01 * abs(-0.02 - f.cmd.elevator_rad) + 1e-3
    assert abs(first.throttle - 0.3) < 0.02
    for k in range(701, 701 + 600):
        f.step(sample(k), k)
    assert f.cmd.mode == 0 and f._fade_w == 1.0


def test_after_a_long_gap_the_dsc_filters_re_anchor_on_the_fresh_sample_with_their_lag_and_keep_the_weights():
    """A long stall or outage (1 s, beyond MAX_CATCH_UP): the filters (38), (42) last ran a second ago; on
    leaving safe mode they re-anchor on the fresh sample's xbar2, xbar3 with the lag they had, so their
    derivatives (53) carry on (z2 = xbar2, z2' = 0 was a kick); the weights stay."""
    f = fc()
    for k in range(200):
        f.step(sample(k, h_ft=110000.0 + 0.05 * k), k)
    lag2, lag3 = f.dsc.z2_dot, f.dsc.z3_dot
    assert lag2 != 0.0 and lag3 != 0.0
    f.enter_safe_mode()  # then 1 s without a sample
    w = f.dsc.gf3.theta.copy()
    back = sample(1200, h_ft=110030.0, gamma_rad=0.002, q_radps=0.003)
    f.leave_safe_mode(back)
    assert np.array_equal(w, f.dsc.gf3.theta)
    f.step(back, 1200)
    assert f.dsc.z2_dot == pytest.approx(lag2, rel=1e-12)
    assert f.dsc.z3_dot == pytest.approx(lag3, rel=1e-12)


@pytest.mark.parametrize("estimator", ["truth", "smo-nn", "smo-model", "ukf"])
def test_a_short_safe_mode_gap_is_caught_up_exactly_like_missed_cycles(estimator):
    """Safe mode for 5 cycles (a re-seed after a short stall) leaves the law where 5 missed cycles leave it:
    every block caught up over the gap, nothing re-seeded or restarted (a re-seed left the law 5 ms behind
    the vehicle and kicked fig6's elevator by 1.4 deg). The bumpless fade (1 % of it for 5 ms) is over within
    the same cycle, which advances it by the cycles elapsed."""
    a, b = fc(estimator), fc(estimator)
    full = estimator == "truth"
    for k in range(300):
        s = sample(k, h_ft=110000.0 + 0.05 * k, full=full)
        a.step(s, k)
        b.step(s, k)
    a.enter_safe_mode()
    back = sample(305, h_ft=110000.0 + 0.05 * 305, full=full)
    a.leave_safe_mode(back)
    a.step(back, 305)
    b.step(back, 305)
    assert a._fade_w == b._fade_w == 1.0
    for x, y in ((a.est.gamma_rad, b.est.gamma_rad), (a.est.alpha_rad, b.est.alpha_rad), (a.dsc.z2, b.dsc.z2),
                 (a.dsc.z3, b.dsc.z3), (a.h_filter.y, b.h_filter.y), (a.pi.integral, b.pi.integral),
                 (a.cmd.elevator_rad, b.cmd.elevator_rad)):
        assert x == y


def test_safe_mode_before_the_first_sample_keeps_the_warm_start_of_the_weights():
    f, g = fc(), fc()
    f.enter_safe_mode()  # no sample yet at start
    f.leave_safe_mode(sample(0))
    assert not f.dsc.weights_loaded
    f.step(sample(0), 0)
    g.step(sample(0), 0)
    assert np.array_equal(f.dsc.gf1.theta, g.dsc.gf1.theta) and f.dsc.z2 == g.dsc.z2


def test_command_filters_keep_the_vehicles_time_base_across_a_missed_sample():
    a, b = fc("truth"), fc("truth")
    for k in range(100):
        a.step(sample(k, full=True), k)
        if k != 57:
            b.step(sample(k, full=True), k)
    assert a.h_filter.y == pytest.approx(b.h_filter.y, rel=0, abs=1e-9)
    assert a.h_filter.y_dot == pytest.approx(b.h_filter.y_dot, abs=1e-12)


def test_state_round_trips_through_a_checkpoint_file(tmp_path):
    f = fc()
    for k in range(300):
        f.step(sample(k, h_ft=110000.0 + 0.01 * k), k)
    write_checkpoint(tmp_path / "c.bin", f.state(), {"mission": "m", "estimator": "smo-nn", "step": 299})
    state, meta = read_checkpoint(tmp_path / "c.bin")
    g = fc()
    g.set_state(state)
    assert meta["step"] == 299
    assert np.array_equal(g.dsc.gf3.theta, f.dsc.gf3.theta)
    assert np.array_equal(g.estimator.obs.gammac.theta, f.estimator.obs.gammac.theta)
    assert g.pi.integral == f.pi.integral and g.h_filter.y == f.h_filter.y
    assert g.estimator.obs.alpha_hat == f.estimator.obs.alpha_hat
    # the resumed computer re-initialises its DSC filters and fades in from the applied elevator
    first = g.step(sample(300, h_ft=110003.0), 300)
    assert abs(first.elevator_rad - (-0.006946)) < 1e-3


def test_a_corrupt_or_truncated_checkpoint_is_refused_clearly(tmp_path):
    from fcs.app.checkpoint import CheckpointError
    f = fc()
    f.step(sample(0), 0)
    write_checkpoint(tmp_path / "c.bin", f.state(), {"mission": "m", "estimator": "smo-nn", "step": 0})
    blob = (tmp_path / "c.bin").read_bytes()
    (tmp_path / "t.bin").write_bytes(blob[:-100])
    (tmp_path / "x.bin").write_bytes(b"junk" + blob)
    for name in ("t.bin", "x.bin", "missing.bin"):
        with pytest.raises(CheckpointError):
            read_checkpoint(tmp_path / name)
