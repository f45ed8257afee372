"""Plant model of section III: trim (ERRATA E1, E4) and open-loop eigenvalues (E4)."""
import numpy as np
import pytest

from sim_bridge.plant.model import dynamics
from sim_bridge.plant.params import PRESETS, plant_params
from sim_bridge.plant.trim import linearise, trim


def sig4(x: float) -> str:
    return f"{x:.4g}"


def test_nominal_trim_residuals_below_1e_9():
    t = trim(PRESETS["nominal"])
    d = dynamics(0.0, t.state(), t.inputs(), PRESETS["nominal"])
    assert abs(d[0]) < 1e-9 and abs(d[2]) < 1e-9 and abs(d[4]) < 1e-9  # Vdot, gammadot, qdot


def test_nominal_trim_matches_errata_e1_to_4_significant_digits():
    t = trim(PRESETS["nominal"])
    assert sig4(t.alpha_rad) == sig4(0.031227)
    assert sig4(t.elevator_rad) == sig4(-0.006946)
    assert sig4(t.beta) == sig4(0.176189)


def test_printed_ct_slope_does_not_trim_at_the_stated_point():
    """ERRATA E1: with the printed 0.022576 the stated trim has Vdot = -0.593 ft/s^2."""
    p = plant_params("nominal", ct_slope=0.022576)
    x = np.array([15060.0, 110000.0, 0.0, 0.031227, 0.0, 0.176189, 0.0])
    d = dynamics(0.0, x, [0.176189, -0.006946], p)
    assert d[0] == pytest.approx(-0.593, abs=0.002)


def test_open_loop_eigenvalues_match_errata_e4():
    p = PRESETS["nominal"]
    t = trim(p)
    A, _ = linearise(p, t.state(), t.inputs())
    ev = np.linalg.eigvals(A[:5, :5])  # airframe states, throttle and elevator frozen
    real = sorted(ev.real)
    assert real[0] == pytest.approx(-0.827, abs=0.001)
    assert real[-1] == pytest.approx(0.715, abs=0.001)
    phugoid = ev[np.abs(ev.imag) > 1e-4]
    assert len(phugoid) == 2 and np.abs(phugoid.imag)[0] == pytest.approx(0.0025, abs=0.0001)
    assert np.min(np.abs(ev)) < 1e-6  # the altitude mode


def test_paper_corner_trim_and_initial_pitch_acceleration_match_errata_e4():
    corner = PRESETS["paper-corner"]
    t = trim(corner)
    assert sig4(t.alpha_rad) == sig4(0.025704)
    assert sig4(t.elevator_rad) == sig4(0.001952)
    assert sig4(t.beta) == sig4(0.167355)
    nominal = trim(PRESETS["nominal"])
    qdot0 = dynamics(0.0, nominal.state(), nominal.inputs(), corner)[4]
    assert qdot0 == pytest.approx(-0.041, abs=0.0005)


def test_paper_corner_short_period_is_stable():
    corner = PRESETS["paper-corner"]
    t = trim(corner)
    A, _ = linearise(corner, t.state(), t.inputs())
    assert np.max(np.linalg.eigvals(A[:5, :5]).real) < 1e-3


def test_paper_corner_is_twice_the_table_1_bounds():
    c = PRESETS["paper-corner"]
    assert (c.dm, c.dI, c.dCMa) == (-0.06, -0.04, -0.2)
    assert (c.dS, c.dc, c.drho, c.dce) == (0.02, 0.02, 0.12, 0.06)


@pytest.mark.parametrize("bad", [{"x": [1, 2, 3], "msg": "shape"},
                                 {"x": [float("nan")] * 7, "msg": "finite"},
                                 {"x": [-1.0, 0, 0, 0, 0, 0, 0], "msg": "positive"}])
def test_dynamics_refuses_bad_state(bad):
    with pytest.raises(ValueError, match=bad["msg"]):
        dynamics(0.0, bad["x"], [0.17, 0.0], PRESETS["nominal"])


def test_unknown_preset_and_parameter_are_refused():
    with pytest.raises(ValueError, match="unknown plant preset"):
        plant_params("worst")
    with pytest.raises(ValueError, match="unknown plant parameter"):
        plant_params("nominal", dmass=0.1)


def test_idle_deceleration_is_drag_over_mass_at_the_trim_with_no_thrust():
    """A slow-down's bound (issue 20): eq (1) at gamma = 0 with C_T(0) = 0 is -D/m, D = qbar S C_D(alpha_trim)."""
    from sim_bridge.plant.trim import idle_deceleration_fps2
    for preset in ("nominal", "paper-corner"):
        p = plant_params(preset)
        t = trim(p)
        qbar_S = 0.5 * p.rho_slugft3 * t.V_fps ** 2 * p.S_ft2
        CD = 0.6450 * t.alpha_rad ** 2 + 0.0043378 * t.alpha_rad + 0.003772            # eq (13)
        assert idle_deceleration_fps2(p) == pytest.approx(qbar_S * CD / p.m_slug, rel=1e-12)
    p = plant_params()
    assert idle_deceleration_fps2(p) == pytest.approx(4.81, abs=0.01)              # README: 4.8 ft/s^2 nominal
    assert idle_deceleration_fps2(p, throttle=0.1) < idle_deceleration_fps2(p)     # some thrust left: slower
    assert idle_deceleration_fps2(p, V_fps=14_000.0) < idle_deceleration_fps2(p)   # slower: less dynamic pressure
