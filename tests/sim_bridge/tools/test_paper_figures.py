"""Figures 2-7 of the paper, reproduced in process at 1 kHz (acceptance of the model issue).

Each 60 s scenario runs once per session (conftest.paper_run) and is checked against the
acceptance figures; the measured numbers are printed so the log shows them.
"""
import numpy as np
import pytest

from sim_bridge.tools.metrics import compute_metrics

pytestmark = pytest.mark.slow   # six 60 s flights in process (5-7 s each), and shorter ones; all in make test


def metrics(paper_run, name, estimator=None):
    sc, r = paper_run(name, estimator)
    m = compute_metrics(r.history, sc, "inprocess", r.diverged, r.divergence_reason)
    print(name, estimator or sc.fcs.estimator, {k: v for k, v in m.items() if isinstance(v, (int, float))})
    return m


@pytest.mark.parametrize("name", ["fig2", "fig4"])
def test_altitude_step_full_state(paper_run, name):
    m = metrics(paper_run, name)
    assert not m["diverged"]
    assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= 40.0
    assert m["altitude_overshoot_ft"] <= 40.0
    assert abs(m["altitude_final_error_ft"]) <= 15.0
    assert m["speed_max_deviation_fps"] <= 1.0
    assert m["elevator_max_abs_deg"] <= 12.0


@pytest.mark.parametrize("name", ["fig3", "fig5"])
def test_speed_step_full_state(paper_run, name):
    m = metrics(paper_run, name)
    assert not m["diverged"]
    assert m["speed_settling_time_s"] is not None and m["speed_settling_time_s"] <= 10.0
    assert m["altitude_max_deviation_ft"] <= 35.0


def test_fig6_altitude_step_with_nn_observer(paper_run):
    m = metrics(paper_run, "fig6")
    assert not m["diverged"]
    assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= 45.0
    assert m["gamma_est_rmse_deg"] <= 0.01
    # Reported, not a target: the NN form keeps the initial 1.5 deg alpha error (ERRATA E16).
    assert 1.0 <= m["alpha_est_rmse_deg"] <= 2.5


def test_fig7_speed_step_with_nn_observer(paper_run):
    m = metrics(paper_run, "fig7")
    assert not m["diverged"]
    assert m["speed_settling_time_s"] is not None and m["speed_settling_time_s"] <= 12.0
    assert m["altitude_max_deviation_ft"] <= 50.0
    assert m["gamma_est_rmse_deg"] <= 0.01


def test_nn_observer_keeps_the_initial_alpha_error_because_theta_is_integrated(paper_run):
    """theta^ = gamma^ + alpha^ integrates q^ + k q~: nothing in the NN form observes the 1.5 deg offset."""
    sc, r = paper_run("fig6")
    h = r.history
    err = np.degrees(h["alpha_rad"] - h["alpha_est_rad"])
    assert abs(err[0] - 1.5) < 1e-3  # observer starts at the nominal trim alpha
    assert np.all(np.abs(err[h["t_s"] > 5] - 1.5) < 0.2)


def test_model_form_observer_in_the_loop_diverges_on_the_uncertain_plant(paper_run):
    """ERRATA E16 documented: the model form (78)-(81) in the loop on the paper-corner plant.

    Its nominal lift and moment are wrong by the Table 1 deltas, alpha^ is biased by degrees, the DSC
    acts on the wrong pitch and the closed loop diverges after about 20 s (E16: 20-34 s).
    """
    sc, r = paper_run("fig6", "smo-model")
    m = metrics(paper_run, "fig6", "smo-model")
    h = r.history
    print("model-form SMO on paper-corner: diverged", r.diverged, r.divergence_reason,
          "at t =", r.steps_run * sc.dt_s, "s")
    assert m["diverged"] and r.divergence_reason
    assert 15.0 < r.steps_run * sc.dt_s < 40.0
    early = (h["t_s"] > 1.0) & (h["t_s"] < 8.0)
    assert np.max(np.abs(np.degrees(h["alpha_rad"][early] - h["alpha_est_rad"][early]))) > 1.5


def test_model_form_with_q_hat_in_eq_81_does_not_diverge_but_converges_slowly():
    """The printed (81) uses q^; then the alpha~ poles are -1.37 and -0.23 (not E14's -0.80 +- 0.52j):
    the loop holds on the uncertain plant for 60 s, and on the nominal plant alpha^ converges 3x slower."""
    from sim_bridge.tools.inprocess_loop import run_inprocess
    from sim_bridge.tools.scenario import load_scenario
    over = {"estimator": "smo-model", "smo": {"alpha_rate_source": "q_hat"}}
    r = run_inprocess(load_scenario("fig6", fcs=over))
    assert not r.diverged
    h = run_inprocess(load_scenario("fig6", duration_s=12.0, plant={"preset": "nominal"}, fcs=over)).history
    err = np.degrees(np.abs(h["alpha_rad"] - h["alpha_est_rad"]))
    assert 0.1 < err[10000] < 0.5


def test_model_form_observer_converges_on_the_nominal_plant():
    """ERRATA E16: on the nominal plant alpha^ converges (1.5 deg -> a few thousandths in 10 s)."""
    from sim_bridge.tools.inprocess_loop import run_inprocess
    from sim_bridge.tools.scenario import load_scenario
    sc = load_scenario("fig6", duration_s=12.0, plant={"preset": "nominal"}, fcs={"estimator": "smo-model"})
    h = run_inprocess(sc).history
    err = np.degrees(np.abs(h["alpha_rad"] - h["alpha_est_rad"]))
    assert err[0] == pytest.approx(1.5, abs=1e-3)
    assert np.max(err[h["t_s"] > 10.0]) < 0.02


def test_closed_loop_is_deterministic_bit_for_bit():
    from sim_bridge.tools.inprocess_loop import run_inprocess
    from sim_bridge.tools.scenario import load_scenario
    a = run_inprocess(load_scenario("fig6", duration_s=5.0)).history
    b = run_inprocess(load_scenario("fig6", duration_s=5.0)).history
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key


def test_zero_initial_weights_kick_the_elevator_about_11_deg():
    """ERRATA E10, kept as an option (dsc.weight_init = "zero"); the default warm start avoids it."""
    from sim_bridge.tools.inprocess_loop import run_inprocess
    from sim_bridge.tools.scenario import load_scenario
    h = run_inprocess(load_scenario("fig2", duration_s=2.0, fcs={"dsc": {"weight_init": "zero"}})).history
    kick = np.degrees(np.max(np.abs(h["elevator_rad"])))
    assert 8.0 < kick < 14.0
