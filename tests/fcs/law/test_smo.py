"""ModelSMO and NNSMO (fcs/law/estimation/smo.py) against hand-computed steps of eqs (78)-(81), (96)-(99).

The reference below is written from the printed equations with the nominal constants of section III
and the gains of sections VI, VII.b, and the ERRATA resolutions the code documents: E1 (C_T slope),
E13 (alpha^' = q - gamma^' + ..., measured q by default, q^ with alpha_rate_source = "q_hat"), E15
(the NN form injects h~ and q~ as (78)-(81) do). Its onboard model L^, M^_yy, T is eqs (3), (6)-(17)
typed in again; its networks use the independent basis (27) of tests/support/law_reference.py. One explicit
Euler step is compared to 1e-12 relative.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fcs.law.config import SMOConfig, smo_euler_dt_limit_s
from fcs.law.estimation import onboard_model as om
from fcs.law.estimation.smo import NNSMO, ModelSMO
from law_reference import RefNet, sat

DT = 0.001
RTOL = 1e-12
# Nominal constants, section III (eqs (18)-(23) with every Delta = 0) and eq (3)
RHO0, S0, CBAR0, M0, I0, CE = 0.24325e-4, 3603.0, 80.0, 9375.0, 7.0e6, 0.0292
MU, R_E = 1.39e16, 20_903_500.0
# Observer gains, section VI (eta_iob, k_*, Phi_*) and the NN parameters of section VII.b
ETA1, ETA2, ETA3, ETA4 = 1.95, 1.5, 0.0001, 0.0082
K_H, K_Q, K_GAMMA, K_ALPHA = 1000.0, 0.1, 1.0, 1.52
PHI_H, PHI_Q = 0.75, 1.0
V_NORM = 15160.0
# (dims, centres per dim, lo, hi, sigma, Gamma, eta); the centre counts are the project's (README "new")
PAPER_NETS = {"qc": (5, 2, -0.2, 0.2, 2.0, 300.0, 0.001),        # f^_qc (97), Gamma_qc, eta_5
              "gammac": (3, 3, 0.0, 2.0, 2.0, 9000.0, 1e-5)}     # f^_gammac (98), Gamma_gammac, eta_6
TRIM = dict(V=15060.0, h=110000.0, alpha=0.031227, dE=-0.006946, beta=0.176189)   # ERRATA E1


# -- the nominal onboard model, eqs (3), (6)-(17) -------------------------------------------------
def c_t(beta):                                   # (14), slope of ERRATA E1
    return 0.02576 * beta if beta < 1.0 else 0.0224 + 0.00336 * beta


def thrust(V, beta):                             # (8)
    return 0.5 * RHO0 * V * V * S0 * c_t(beta)


def lift_hat(V, alpha):                          # L^ of (80): (7), (12)
    return 0.5 * RHO0 * V * V * S0 * 0.6203 * alpha


def moment_hat(V, alpha, q, dE):                 # M^_yy of (79): (9), (15)-(17)
    cm_alpha = -0.035 * alpha ** 2 + 0.036617 * alpha + 5.3261e-6
    cm_q = (CBAR0 / (2.0 * V)) * q * (-6.796 * alpha ** 2 + 0.3015 * alpha - 0.2289)
    cm_de = CE * (dE - alpha)
    return 0.5 * RHO0 * V * V * S0 * CBAR0 * (cm_alpha + cm_q + cm_de)


def gamma_dot_hat(V, h, gamma, alpha, T):        # first terms of (80), eq (3) with r = h + R_E (10)
    r = h + R_E
    return (lift_hat(V, alpha) + T * math.sin(alpha)) / (M0 * V) - (MU - V * V * r) * math.cos(gamma) / (V * r * r)


# -- the observer step --------------------------------------------------------------------------
def ref_nets() -> dict:
    return {k: RefNet(*v) for k, v in PAPER_NETS.items()}


def ref_step(x, V, h, q, dE, beta, dt=DT, nets=None, rate="q", adapt=True) -> tuple:
    """One explicit-Euler step of (78)-(81) (nets None) or (96)-(99) (nets given); returns the new
    (h^, q^, gamma^, alpha^), the derivatives and (h~, q~)."""
    hh, qh, gh, ah = x
    ht, qt = h - hh, q - qh
    sh, sq = sat(ht / PHI_H), sat(qt / PHI_Q)
    if nets is None:
        g_model = gamma_dot_hat(V, h, gh, ah, thrust(V, beta))                      # (80)
        q_model = moment_hat(V, ah, q, dE) / I0                                     # (79)
    else:
        vn = V / V_NORM
        nets["qc"].basis([gh, gh + ah, q, dE, vn])                                  # (97), (107)
        nets["gammac"].basis([gh, gh + ah, vn])                                     # (98), (115)
        q_model, g_model = nets["qc"].out(), nets["gammac"].out()
    h_dot = V * math.sin(gh) + ETA1 * ht + K_H * sh                                 # (78) / (96)
    q_dot = q_model + ETA2 * qt + K_Q * sq                                          # (79) / (97)
    g_dot = g_model + ETA3 * ht + K_GAMMA * sh                                      # (80) / (98), E15
    a_dot = (qh if rate == "q_hat" else q) - g_dot + ETA4 * qt + K_ALPHA * sq       # (81) / (99), E13
    if nets is not None and adapt:
        nets["qc"].euler(qt, dt)                                                    # after (111)
        nets["gammac"].euler(K_H / V * sh, dt)                                      # after (121)
    new = (hh + dt * h_dot, qh + dt * q_dot, gh + dt * g_dot, ah + dt * a_dot)
    return new, (h_dot, q_dot, g_dot, a_dot), (ht, qt)


def obs_x(o) -> tuple:
    return (o.h_hat, o.q_hat, o.gamma_hat, o.alpha_hat)


def assert_step(o, x0, new, derivs, errs, what: str) -> None:
    assert (o.h_err, o.q_err) == pytest.approx(errs, rel=RTOL, abs=1e-15), what
    for name, a, b in zip(("h^", "q^", "gamma^", "alpha^"), obs_x(o), new):
        assert a == pytest.approx(b, rel=RTOL, abs=1e-18), f"{what}: {name}"
    # h^ ~ 1.1e5 ft moves by ~0.01-1 ft a step: check h^' itself, to the rounding of h^ (ulp / dt)
    tol = 4.0 * math.ulp(x0[0]) / DT
    assert (o.h_hat - x0[0]) / DT == pytest.approx(derivs[0], abs=tol), f"{what}: h^'"


# Measurement (V, h, q), commands (dE, beta) and an estimate (h^, q^, gamma^, alpha^) per case
CASES = {
    "unsaturated": (15060.0, 110000.0, 0.001, -0.0069, 0.18, (110000.0 - 0.3, 0.0005, 0.002, 0.031)),
    "h~ saturated +": (15060.0, 110000.0, 0.001, -0.0069, 0.18, (110000.0 - 5.0, 0.0005, 0.002, 0.031)),
    "h~, q~ saturated -": (15100.0, 110400.0, -0.02, 0.004, 1.3, (110402.0, 1.28, -0.001, 0.045)),
}


def make_model(**over) -> ModelSMO:
    return ModelSMO(dataclasses.replace(SMOConfig(), **over))


# -- configuration and the onboard model ----------------------------------------------------------
def test_smo_defaults_are_the_section_VI_and_VII_b_gains():
    c = SMOConfig()
    assert (c.eta1_ob, c.eta2_ob, c.eta3_ob, c.eta4_ob) == (ETA1, ETA2, ETA3, ETA4)
    assert (c.k_h, c.k_q, c.k_gamma, c.k_alpha) == (K_H, K_Q, K_GAMMA, K_ALPHA)
    assert (c.phi_h_ft, c.phi_q_radps, c.V_norm_fps) == (PHI_H, PHI_Q, V_NORM)
    assert c.alpha_rate_source == "q"   # ERRATA E13/E14: the measured q of (89)
    for k, v in PAPER_NETS.items():
        n = getattr(c, k)
        assert (n.dims, n.centres_per_dim, n.lo, n.hi, n.sigma, n.gain, n.leakage) == v, k


@pytest.mark.parametrize("beta", [0.18, 1.3])
def test_onboard_model_is_eqs_3_and_6_to_17_with_nominal_constants(beta):
    """T (8), (14) on both branches; the model terms of (80) (L^, T sin alpha^, gravity) and of
    (79) (M^_yy / I_0 with the measured q in C_M(q))."""
    V, h, gamma, alpha, q, dE = 15100.0, 110400.0, 0.002, 0.031, 0.001, -0.0069
    T = thrust(V, beta)
    assert om.thrust_lbf(V, beta) == pytest.approx(T, rel=RTOL)
    assert om.gamma_dot_nominal(V, h, gamma, alpha, T) == pytest.approx(gamma_dot_hat(V, h, gamma, alpha, T), rel=RTOL)
    assert om.q_dot_nominal(V, alpha, q, dE) == pytest.approx(moment_hat(V, alpha, q, dE) / I0, rel=RTOL)


def test_onboard_model_balances_at_the_E1_trim():
    """At the ERRATA E1 trim (6 digits) the nominal (79), (80) model terms vanish to the rounding."""
    t = TRIM
    T = om.thrust_lbf(t["V"], t["beta"])
    assert abs(om.gamma_dot_nominal(t["V"], t["h"], 0.0, t["alpha"], T)) < 1e-7   # rad/s
    assert abs(om.q_dot_nominal(t["V"], t["alpha"], 0.0, t["dE"])) < 1e-5          # rad/s^2


# -- model form (78)-(81) -------------------------------------------------------------------------
@pytest.mark.parametrize("rate", ["q", "q_hat"])
@pytest.mark.parametrize("case", list(CASES))
def test_model_smo_one_step_eqs_78_to_81(case, rate):
    """One Euler step of (78)-(81) with the sat() boundary layers, inside and outside them, and the
    alpha^ rate from the measured q (default) or q^ (alpha_rate_source = "q_hat")."""
    V, h, q, dE, beta, x0 = CASES[case]
    o = make_model(alpha_rate_source=rate)
    o.reset(*x0)
    o.advance(V, h, q, dE, beta, DT)
    new, derivs, errs = ref_step(x0, V, h, q, dE, beta, rate=rate)
    assert_step(o, x0, new, derivs, errs, case)


def test_model_smo_injections_saturate_at_k_outside_the_boundary_layer():
    """|h~| > Phi_h: the h^ injection of (78) is eta1 h~ + k_h exactly; inside, eta1 h~ + k_h h~/Phi_h."""
    V, h, q, dE, beta, x0 = CASES["h~ saturated +"]
    for h_err, expect in ((5.0, ETA1 * 5.0 + K_H), (0.3, ETA1 * 0.3 + K_H * 0.3 / PHI_H),
                          (-0.75, -ETA1 * 0.75 - K_H), (-2.0, -ETA1 * 2.0 - K_H)):
        o = make_model()
        start = (h - h_err,) + x0[1:]
        o.reset(*start)
        o.advance(V, h, q, dE, beta, DT)
        injection = (o.h_hat - start[0]) / DT - V * math.sin(start[2])
        assert injection == pytest.approx(expect, rel=1e-9), h_err


def test_model_smo_q_hat_rate_differs_by_dt_times_q_tilde_E13():
    """The two readings of (81): alpha^ after one step differs by exactly dt (q^ - q)."""
    V, h, q, dE, beta, x0 = CASES["unsaturated"]
    a, b = make_model(), make_model(alpha_rate_source="q_hat")
    for o in (a, b):
        o.reset(*x0)
        o.advance(V, h, q, dE, beta, DT)
    assert b.alpha_hat - a.alpha_hat == pytest.approx(DT * (x0[1] - q), rel=1e-9)
    assert obs_x(a)[:3] == obs_x(b)[:3]


def test_model_smo_six_steps_along_moving_measurements():
    """Six steps of (78)-(81) with V, h, q, dE, beta all changing, the h~ layer entered and left."""
    o = make_model()
    x = (110000.0 - 1.2, 0.0, 0.0, 0.04)
    o.reset(*x)
    for k in range(6):
        V, h, q, dE, beta = 15060.0 + 2.0 * k, 110000.0 + 0.5 * k, 0.001 - 3e-4 * k, -0.0069 + 1e-4 * k, 0.18
        x0 = obs_x(o)
        o.advance(V, h, q, dE, beta, DT)
        x, derivs, errs = ref_step(x, V, h, q, dE, beta)
        assert_step(o, x0, x, derivs, errs, f"step {k}")
    assert abs(o.h_err) < PHI_H  # it started saturated (1.2 ft) and entered the layer


# -- NN form (96)-(99) ----------------------------------------------------------------------------
def random_weights(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    return {"qc": rng.normal(0.0, 0.05, 32), "gammac": rng.normal(0.0, 0.002, 27)}


def make_nn(weights: dict | None, x0: tuple, **over) -> tuple[NNSMO, dict]:
    o = NNSMO(dataclasses.replace(SMOConfig(), **over), DT)
    o.reset(*x0)
    nets = ref_nets()
    if weights is not None:
        d = o.state()
        for k, w in weights.items():
            d[f"theta_{k}"] = w
            nets[k].theta = w.copy()
        o.set_state(d)
    return o, nets


def assert_weights(o: NNSMO, nets: dict, what: str) -> None:
    for k, n in o.networks().items():
        ref = nets[k].theta
        np.testing.assert_allclose(n.theta, ref, rtol=RTOL, atol=RTOL * float(np.max(np.abs(ref))),
                                   err_msg=f"{what}: theta_{k}")


def test_nn_smo_bases_are_eq_27_of_the_estimated_state():
    """xi_qc(gamma^, theta^ = gamma^ + alpha^, q, dE, V/V_n) and xi_gammac(gamma^, theta^, V/V_n)."""
    V, h, q, dE, beta, x0 = CASES["unsaturated"]
    o, nets = make_nn(None, x0)
    o.advance(V, h, q, dE, beta, DT)
    ref_step(x0, V, h, q, dE, beta, nets=nets)
    for k, n in o.networks().items():
        np.testing.assert_allclose(n.xi, nets[k].xi, rtol=RTOL, atol=0, err_msg=k)


@pytest.mark.parametrize("rate", ["q", "q_hat"])
@pytest.mark.parametrize("case", list(CASES))
def test_nn_smo_one_step_eqs_96_to_99_and_update_laws(case, rate):
    """One step of (96)-(99) with non-zero weights (both networks feed the step) and the laws
    theta_qc' = Gamma_qc (q~ xi_qc - eta5 theta_qc), theta_gc' = Gamma_gc ((k_h/V) sat(h~/Phi_h)
    xi_gc - eta6 theta_gc) after (111), (121)."""
    V, h, q, dE, beta, x0 = CASES[case]
    o, nets = make_nn(random_weights(7), x0, alpha_rate_source=rate)
    o.advance(V, h, q, dE, beta, DT)
    new, derivs, errs = ref_step(x0, V, h, q, dE, beta, nets=nets, rate=rate)
    assert_step(o, x0, new, derivs, errs, case)
    assert_weights(o, nets, case)


def test_nn_smo_eight_steps_from_zero_weights():
    """Eight steps of (96)-(99) from the default zero weights along moving measurements."""
    x = (110000.0 - 0.9, 0.0004, 0.001, 0.033)
    o, nets = make_nn(None, x)
    for k in range(8):
        V, h, q, dE, beta = 15060.0 + 2.0 * k, 110000.0 + 0.4 * k, 0.001 - 2e-4 * k, -0.0069 + 2e-4 * k, 0.18
        x0 = obs_x(o)
        o.advance(V, h, q, dE, beta, DT)
        x, derivs, errs = ref_step(x, V, h, q, dE, beta, nets=nets)
        assert_step(o, x0, x, derivs, errs, f"step {k}")
        assert_weights(o, nets, f"step {k}")
    assert np.any(o.qc.theta) and np.any(o.gammac.theta)


def test_nn_smo_frozen_holds_the_weights_and_still_propagates():
    """frozen (safe mode): no update law runs; (96)-(99) still integrate with the held networks."""
    V, h, q, dE, beta, x0 = CASES["h~ saturated +"]
    w = random_weights(11)
    o, nets = make_nn(w, x0)
    o.frozen = True
    x = x0
    for _ in range(3):
        o.advance(V, h, q, dE, beta, DT)
        x, _, _ = ref_step(x, V, h, q, dE, beta, nets=nets, adapt=False)
    assert obs_x(o) == pytest.approx(x, rel=RTOL)
    for k, n in o.networks().items():
        assert np.array_equal(n.theta, w[k]), k
    o.frozen = False
    o.advance(V, h, q, dE, beta, DT)
    assert not np.array_equal(o.qc.theta, w["qc"])


def test_nn_smo_refuses_a_step_other_than_its_build_dt_and_keeps_its_state():
    """The bank folds dt into Gamma: advance(dt != build dt) is an error, not a silent wrong law."""
    V, h, q, dE, beta, x0 = CASES["unsaturated"]
    o, _ = make_nn(random_weights(3), x0)
    before = o.state()
    with pytest.raises(ValueError, match="dt"):
        o.advance(V, h, q, dE, beta, 0.002)
    after = o.state()
    assert obs_x(o) == x0
    for k, v in before.items():
        assert np.array_equal(np.asarray(after[k]), np.asarray(v)), k


# -- both forms: reseed, state round trip -------------------------------------------------------
@pytest.mark.parametrize("form", ["model", "nn"])
def test_smo_reseed_moves_only_the_measured_estimates(form):
    """reseed(h, q): h^ = h, q^ = q; gamma^, alpha^ and the weights are kept (no bump)."""
    V, h, q, dE, beta, x0 = CASES["h~, q~ saturated -"]
    o = make_model() if form == "model" else make_nn(random_weights(5), x0)[0]
    o.reset(*x0)
    for _ in range(3):
        o.advance(V, h, q, dE, beta, DT)
    before = o.state()
    o.reseed(h, q)
    assert (o.h_hat, o.q_hat) == (h, q)
    assert (o.gamma_hat, o.alpha_hat) == (before["gamma_hat"], before["alpha_hat"])
    for k, n in o.networks().items():
        assert np.array_equal(n.theta, before[f"theta_{k}"])


@pytest.mark.parametrize("form", ["model", "nn"])
def test_smo_state_round_trip_continues_bit_identically(form):
    """state() / set_state(): h^, q^, gamma^, alpha^ of (78)-(81) and the (97), (98) weights; a second
    observer continues exactly."""
    V, h, q, dE, beta, x0 = CASES["unsaturated"]
    def build():
        return make_model() if form == "model" else NNSMO(SMOConfig(), DT)
    a = build()
    a.reset(*x0)
    for k in range(4):
        a.advance(V, h + k, q, dE, beta, DT)
    d = a.state()
    b = build()
    b.set_state(d)
    for k in range(4, 8):
        a.advance(V, h + k, q, dE, beta, DT)
        b.advance(V, h + k, q, dE, beta, DT)
        assert obs_x(b) == obs_x(a)
    for k, n in a.networks().items():
        assert np.array_equal(b.networks()[k].theta, n.theta)
        assert not np.array_equal(d[f"theta_{k}"], n.theta)  # state() is a copy, not a view


# -- properties of the model form ----------------------------------------------------------------
def linearised_error_dynamics(dt: float = DT, **over) -> tuple[np.ndarray, np.ndarray]:
    """Jacobian of the code's one-step map at the E1 trim with the estimate on the truth (the plant
    at rest, so the error dynamics are the map's): (A = (J - I) / dt, J), by central differences
    well inside the boundary layers."""
    o = make_model(**over)
    t = TRIM
    x0 = np.array([t["h"], 0.0, 0.0, t["alpha"]])
    eps = np.array([1e-4, 1e-7, 1e-9, 1e-7])

    def step(x):
        o.reset(*x)
        o.advance(t["V"], t["h"], 0.0, t["dE"], t["beta"], dt)
        return np.array(obs_x(o))

    J = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps[j]
        J[:, j] = (step(x0 + e) - step(x0 - e)) / (2.0 * eps[j])
    return (J - np.eye(4)) / dt, J


def test_model_smo_linearised_error_poles_are_those_of_E14():
    """ERRATA E14: near -1320 (k_h / Phi_h), -15.3 and -0.80 +- 0.52j with the measured q in (81);
    compared within the errata's printed digits (+-5, +-0.05, +-0.01)."""
    A, _ = linearised_error_dynamics()
    ev = sorted(np.linalg.eigvals(A), key=lambda z: z.real)
    assert ev[0].real == pytest.approx(-1320.0, abs=5.0) and abs(ev[0].imag) < 1e-6
    assert ev[1].real == pytest.approx(-15.3, abs=0.05) and abs(ev[1].imag) < 1e-6
    pair = ev[2:]
    for z in pair:
        assert z.real == pytest.approx(-0.80, abs=0.01)
        assert abs(z.imag) == pytest.approx(0.52, abs=0.01)
    assert pair[0].imag == pytest.approx(-pair[1].imag)


def test_model_smo_q_hat_rate_gives_the_slow_real_poles():
    """With q^ in (81) as printed (alpha_rate_source = "q_hat") the pair becomes -1.37 and -0.23."""
    A, _ = linearised_error_dynamics(alpha_rate_source="q_hat")
    ev = sorted(np.linalg.eigvals(A).real)
    assert np.max(np.abs(np.linalg.eigvals(A).imag)) < 1e-6
    assert ev[2] == pytest.approx(-1.37, abs=0.01) and ev[3] == pytest.approx(-0.23, abs=0.01)


def test_model_smo_euler_map_is_stable_up_to_the_config_dt_limit():
    """E14: explicit Euler on the -1320 mode: the one-step map is contracting at 1 ms and at the
    limit the config enforces (2 / (eta1 + k_h/Phi_h) = 1.498 ms), and not at 1.6 ms."""
    limit = smo_euler_dt_limit_s(SMOConfig())
    assert limit == pytest.approx(2.0 / (ETA1 + K_H / PHI_H), rel=RTOL)
    for dt, stable in ((DT, True), (limit, True), (1.6e-3, False)):
        _, J = linearised_error_dynamics(dt)
        rho = float(np.max(np.abs(np.linalg.eigvals(J))))
        assert (rho < 1.0) == stable, (dt, rho)
