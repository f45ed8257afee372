"""UKF estimator (fcs.law.estimation.ukf): closed-loop acceptance on fig6, observability of the aero scale,
input rejection, covariance reset, scheduling of the correction, output blending and the hot path."""
import gc
import math
import tracemalloc

import numpy as np
import pytest

from fcs.law.config import ConfigError, load_config
from fcs.law.estimation import onboard_model as om
from fcs.law.estimation.estimator import Estimate, make_estimator
from fcs.law.input_check import MISSING_CHANNEL as REJECT_MISSING_CHANNEL, NON_FINITE as REJECT_NON_FINITE, OUT_OF_RANGE as REJECT_OUT_OF_RANGE
from fcs.law.estimation.ukf import UKFEstimator
from fcs.law.estimation.ukf_model import IX_ALPHA, IX_H, IX_KA, IX_Q, IX_V, N_X, derivative
from fcs.law.flight_computer import FlightComputer
from fcs.law.records import VALID_H, VALID_SMO, SensorSample
from sim_bridge.tools.metrics import compute_metrics
from sim_bridge.plant.plant_sim import PlantSim
from sim_bridge.tools.closed_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario, scenario_from_dict
from sim_bridge.plant.params import PlantParams
from sim_bridge.plant.trim import trim

FIG6_NOMINAL = {   # fig6 (2000 ft step, alpha(0) 1.5 deg above trim) on the nominal plant, UKF in the loop
    "name": "fig6-nominal-ukf",
    "duration_s": 60.0,
    "plant": {"preset": "nominal"},
    "initial": {"alpha_deg": 1.5},
    "commands": {"altitude_steps": [[0.0, 2000.0]]},
    "fcs": {"estimator": "ukf"},
    "sensors": {"suite": "air-data", "preset": "ideal"},
}


def _metrics(sc):
    r = run_inprocess(sc)
    m = compute_metrics(r.history, sc, "inprocess", r.diverged, r.divergence_reason)
    print(sc.name, {k: v for k, v in m.items() if isinstance(v, float)})
    return m


@pytest.mark.slow  # a closed-loop flight in process (3-10 s)
def test_acceptance_fig6_nominal_ideal_sensors_estimate_accuracy():
    m = _metrics(scenario_from_dict(FIG6_NOMINAL))
    assert not m["diverged"]
    assert m["gamma_est_rmse_deg"] <= 0.01
    assert m["alpha_est_rmse_deg"] <= 0.05


@pytest.mark.slow  # a closed-loop flight in process (3-10 s)
def test_acceptance_fig6_corner_plant_ukf_in_the_loop_settles():
    sc = load_scenario("fig6", fcs={"estimator": "ukf"})
    assert sc.plant_preset == "paper-corner" and sc.sensor_suite == "air-data"
    m = _metrics(sc)
    assert not m["diverged"]
    assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= 45.0


@pytest.mark.slow  # a closed-loop flight in process (3-10 s)
def test_speed_step_makes_the_aero_scale_observable_on_the_corner_plant():
    """fig7 (throttle step): k_aero = (1 + drho)(1 + dS)/(1 + dm) - 1 = 0.2153 is estimated from V'
    (the thrust is known), and with it alpha from the lift, with V, h, q only."""
    sc = load_scenario("fig7", fcs={"estimator": "ukf"}, duration_s=15.0)
    err = []
    holder = {}

    def after_step(k, plant, fc):
        holder["fc"] = fc
        if k * sc.dt_s >= 5.0:
            err.append(plant.integ.x[3] - fc.est.alpha_rad)

    r = run_inprocess(sc, after_step=after_step)
    assert not r.diverged
    k_true = (1.12 * 1.02 / 0.94) - 1.0
    assert abs(holder["fc"].estimator.xf[IX_KA] - k_true) < 0.05
    assert np.degrees(np.sqrt(np.mean(np.square(err)))) <= 0.05


# -- unit tests on a plant held at trim --------------------------------------------------------
def trim_samples(n, suite="air-data", alpha_offset_rad=0.0):
    p = PlantParams()
    t = trim(p)
    x0 = t.state()
    x0[3] += alpha_offset_rad
    plant = PlantSim(p, x0, 0.001, suite)
    plant.beta_c, plant.elevator_rad = t.beta, t.elevator_rad
    out = []
    for _ in range(n):
        s = SensorSample()
        plant.sample(s)
        out.append((s, list(plant.integ.x)))
        plant.advance()
    return out, t


def ukf(**over):
    return UKFEstimator(load_config({"estimator": "ukf", "ukf": over} if over else {"estimator": "ukf"}))


def fly(est, samples, t, start=0):
    e = Estimate()
    for s, _ in samples[start:]:
        est.output(s, e)
        est.advance(s, t.elevator_rad, t.beta, 0.001)
    return e


def test_derivative_matches_the_onboard_model_with_zero_parameters():
    x = [15060.0, 110000.0, 0.01, 0.03, 0.002] + [0.0] * (N_X - 5)
    T = om.thrust_lbf(15060.0, 0.2)
    d = derivative(x, -0.007, T, (0.1,) * 5)
    assert d[0] == pytest.approx(om.v_dot_nominal(15060.0, 110000.0, 0.01, 0.03, T), rel=1e-12)
    assert d[2] == pytest.approx(om.gamma_dot_nominal(15060.0, 110000.0, 0.01, 0.03, T), rel=1e-12)
    assert d[4] == pytest.approx(om.q_dot_nominal(15060.0, 0.03, 0.002, -0.007), rel=1e-12)
    assert d[3] == pytest.approx(0.002 - d[2], rel=1e-12)


def test_nan_and_out_of_bounds_samples_are_rejected_counted_and_not_fed():
    samples, t = trim_samples(200)
    est = ukf()
    est.reset(samples[0][0])
    fly(est, samples[:100], t)
    bad_nan, bad_range, bad_missing = SensorSample(), SensorSample(), SensorSample()
    for b in (bad_nan, bad_range, bad_missing):
        b.copy_from(samples[100][0])
    bad_nan.h_ft = math.nan
    bad_range.V_fps = 1.0e6
    bad_missing.valid = VALID_SMO & ~VALID_H
    assert est.check(bad_nan) == REJECT_NON_FINITE
    assert est.check(bad_range) == REJECT_OUT_OF_RANGE
    assert est.check(bad_missing) == REJECT_MISSING_CHANNEL
    e = Estimate()
    for b in (bad_nan, bad_range, bad_missing):
        est.output(b, e)
        est.advance(b, t.elevator_rad, t.beta, 0.001)
    assert est.input_rejects == [1, 1, 1]
    # a bad value must not reach the filter: with V = 1e6 or h = NaN fed, the estimate would be ruined
    e = fly(est, samples, t, start=103)
    assert est.covariance_resets == 0
    assert all(math.isfinite(v) for v in est.xf)
    assert abs(e.V_fps - samples[-1][1][0]) < 0.5 and abs(e.h_ft - samples[-1][1][1]) < 0.5
    assert abs(e.gamma_rad) < 1e-4


def test_a_nan_ins_pitch_is_refused_before_it_reaches_the_filter():
    """The flight computer's check (shared with the UKF's own, fcs.law.input_check) refuses a
    sample whose measured theta is NaN: counted, the command held, the filter untouched."""
    samples, t = trim_samples(60, suite="air-data+ins")
    cfg = load_config({"estimator": "ukf"})
    from fcs.law.control.commands import CommandSchedule
    fc = FlightComputer(cfg, CommandSchedule())
    for k, (s, _) in enumerate(samples):
        if k == 30:
            s.theta_rad = math.nan
        fc.step(s, k)
        if k % 20 == 5:  # the UKF's 50 Hz slow task, on the tick the fcs task table gives it
            fc.estimator_task(k)
    assert fc.input_rejects == [1, 0, 0]  # non_finite
    assert math.isfinite(fc.est.alpha_rad) and math.isfinite(fc.est.gamma_rad)
    assert fc.estimator.covariance_resets == 0


@pytest.mark.parametrize("poison", ["nan", "not_pd"])
def test_bad_covariance_resets_from_measurements_and_raises_the_event(poison):
    samples, t = trim_samples(120)
    est = ukf()
    est.reset(samples[0][0])
    fly(est, samples[:50], t)
    if poison == "nan":
        est.ukf.P[3, 3] = math.nan
    else:
        est.ukf.P[:] = -np.eye(N_X)
    est.auto_correct = False
    fly(est, samples[50:60], t, start=0)
    assert est.correct(60) is True
    assert est.covariance_resets == 1
    assert est.take_reset_event() is True and est.take_reset_event() is False
    P = est.ukf.P
    assert np.all(np.isfinite(P))
    np.linalg.cholesky(P)
    last = samples[59][0]
    assert est.xf[IX_V] == last.V_fps and est.xf[IX_H] == last.h_ft and est.xf[IX_Q] == last.q_radps
    # and it carries on filtering normally
    est.auto_correct = True
    fly(est, samples[60:], t)
    assert est.covariance_resets == 1 and est.corrections >= 2


def test_auto_correction_runs_on_the_right_steps_and_manual_scheduling_matches():
    samples, t = trim_samples(101, alpha_offset_rad=math.radians(0.5))
    auto = ukf()
    assert auto.correct_rate_hz == pytest.approx(50.0) and auto.period_steps == 20
    auto.reset(samples[0][0])
    fly(auto, samples[:100], t)
    assert auto.corrections == 4 and auto.health.last_correct_tick == 80
    fly(auto, samples[100:101], t)
    assert auto.corrections == 5 and auto.health.last_correct_tick == 100
    manual = UKFEstimator(load_config({"estimator": "ukf"}), auto_correct=False)
    manual.reset(samples[0][0])
    e = Estimate()
    for s, _ in samples[:100]:
        manual.output(s, e)
        manual.advance(s, t.elevator_rad, t.beta, 0.001)
        if manual.correction_due:
            assert manual.correct(s.step) is True
            assert manual.correct(s.step) is False     # nothing propagated since
    assert manual.corrections == 5                     # after steps 19, 39, ..., 99
    assert manual.xf[IX_ALPHA] == pytest.approx(auto.xf[IX_ALPHA], abs=math.radians(0.05))
    fast = ukf(correct_rate_hz=100.0)
    assert fast.period_steps == 10


def test_same_inputs_same_estimates():
    samples, t = trim_samples(300, alpha_offset_rad=math.radians(1.0))
    runs = []
    for _ in range(2):
        est = ukf()
        est.reset(samples[0][0])
        e = fly(est, samples, t)
        runs.append((e.gamma_rad, e.alpha_rad, tuple(est.xf), est.ukf.P.tobytes()))
    assert runs[0] == runs[1]


def test_skipped_samples_are_propagated_and_backward_steps_counted():
    samples, t = trim_samples(80)
    est = ukf()
    est.reset(samples[0][0])
    fly(est, samples[:40], t)
    fly(est, samples[42:60], t)          # two samples never reached the estimator
    assert est.health.skipped_steps == 2 and est.health.step_discontinuities == 0
    fly(est, samples[50:51], t)          # step going backwards
    assert est.health.step_discontinuities == 1


def _alpha_steps(blend_time_s):
    samples, t = trim_samples(400, alpha_offset_rad=math.radians(1.0))
    est = ukf(blend_time_s=blend_time_s)
    est.reset(samples[0][0])
    e = Estimate()
    out = []
    for s, _ in samples:
        est.output(s, e)
        out.append(e.alpha_rad)
        est.advance(s, t.elevator_rad, t.beta, 0.001)
    return np.max(np.abs(np.diff(out)))


def test_blending_removes_the_steps_of_the_corrections_from_the_output():
    jump = _alpha_steps(0.0)
    smooth = _alpha_steps(0.3)
    assert jump > math.radians(0.05)            # a correction lands in one step
    assert smooth < jump / 20.0


def test_loop_rate_part_does_not_allocate():
    samples, t = trim_samples(12_000)
    est = UKFEstimator(load_config({"estimator": "ukf"}), auto_correct=False)
    est.reset(samples[0][0])
    e = Estimate()

    def run(a, b):
        for s, _ in samples[a:b]:
            est.output(s, e)
            est.advance(s, t.elevator_rad, t.beta, 0.001)

    run(0, 1000)
    gc.collect()
    tracemalloc.start()
    before, _ = tracemalloc.get_traced_memory()
    run(1000, 11_000)
    gc.collect()
    after, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert after - before < 2000


def test_make_estimator_builds_the_ukf_and_config_is_checked():
    est = make_estimator(load_config({"estimator": "ukf"}))
    # the flight computer schedules the correction as a task of its own
    assert isinstance(est, UKFEstimator) and not est.auto_correct and est.required_valid == VALID_SMO
    assert est.networks() == {}
    for bad, key in [({"correct_rate_hz": 30.0}, "correct_rate_hz"), ({"sigma_h_ft": -1.0}, "sigma_h_ft"),
                     ({"delay_h_s": 2.0}, "delay_h_s"), ({"ut_alpha": 1.5}, "ut_alpha"),
                     ({"k_aero_sigma": math.inf}, "k_aero_sigma"), ({"use_measured_q": 1}, "use_measured_q")]:
        with pytest.raises(ConfigError, match=key):
            load_config({"estimator": "ukf", "ukf": bad})
    load_config({"estimator": "truth", "dt_s": 0.003})   # the rate check only binds the UKF


def test_a_bad_first_sample_waits_for_a_good_one_instead_of_crashing():
    samples, t = trim_samples(60)
    est = ukf()
    bad = SensorSample()
    bad.copy_from(samples[0][0])
    bad.V_fps = math.nan
    est.reset(bad)
    assert not est.initialised
    e = Estimate()
    est.output(bad, e)
    est.advance(bad, t.elevator_rad, t.beta, 0.001)
    assert est.input_rejects[REJECT_NON_FINITE] == 1
    fly(est, samples, t, start=1)
    assert est.initialised and est.xf[IX_V] == pytest.approx(samples[-1][1][0], abs=0.5)
    assert est.covariance_resets == 0


def test_a_mean_with_a_non_physical_speed_restarts_from_the_measurements():
    samples, t = trim_samples(40)
    est = ukf()
    est.reset(samples[0][0])
    fly(est, samples[:10], t)
    est.xf[IX_V] = 0.0                   # the model divides by V
    fly(est, samples[10:], t)
    assert est.covariance_resets == 1 and est.take_reset_event()
    assert est.xf[IX_V] == pytest.approx(samples[-1][1][0], abs=0.5)


def test_reseed_takes_v_h_q_from_the_sample_and_keeps_gamma_alpha():
    samples, t = trim_samples(300, alpha_offset_rad=math.radians(0.5))
    est = ukf()
    est.reset(samples[0][0])
    fly(est, samples[:200], t)
    gamma, alpha = est.xf[2], est.xf[IX_ALPHA]
    s = samples[260][0]                  # after a 60-sample outage
    est.reseed(s)
    assert est.xf[2] == gamma and est.xf[IX_ALPHA] == alpha
    assert est.xf[IX_V] == s.V_fps and est.xf[IX_H] == s.h_ft
    assert est.sigma(IX_H) == pytest.approx(est.cfg.ukf.init_sigma_h_ft)
    fly(est, samples, t, start=260)
    assert est.health.skipped_steps == 0 and est.health.step_discontinuities == 0 and est.covariance_resets == 0


def test_checkpoint_state_round_trip_and_bad_state_refused():
    samples, t = trim_samples(200, alpha_offset_rad=math.radians(0.5))
    a = ukf()
    a.reset(samples[0][0])
    fly(a, samples[:100], t)
    saved = {k: np.asarray(v, dtype=float) for k, v in a.state().items()}   # as fcs.app.checkpoint stores it
    b = ukf()
    b.set_state(saved)
    b.reseed(samples[100][0])
    a.reseed(samples[100][0])
    ea, eb = fly(a, samples, t, start=100), fly(b, samples, t, start=100)
    assert (ea.gamma_rad, ea.alpha_rad) == (eb.gamma_rad, eb.alpha_rad)
    c = ukf()
    before = list(c.xf)
    for bad in ({**saved, "P": -np.eye(N_X)}, {**saved, "x": saved["x"][:5]}, {"x": saved["x"]},
                {**saved, "xf": np.full(N_X, np.nan)}):
        with pytest.raises(ValueError, match="ukf state"):
            c.set_state(bad)
    assert c.xf == before
