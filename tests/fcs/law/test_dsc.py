"""DSCController (fcs/law/control/dsc.py) against hand-computed steps of eqs (30)-(50).

The reference below is written from the printed equations and the paper's section VII.a constants
(with ERRATA E1 trim, E7 network domains, E10 warm start): its own Gaussian basis (27) on an even
grid (tests/support/law_reference.py), the filters (38), (42) discretised exactly, the update laws (36),
(37), (49), (50) by explicit Euler with sigma-modification. Agreement is asked to 1e-12 relative.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from fcs.law.config import DSCConfig
from fcs.law.control.dsc import DSCController
from block_steps import dsc_step
from law_reference import RefNet

DT = 0.001
DE_TRIM = -0.006946                 # ERRATA E1
ALPHA1, ALPHA2, ALPHA3 = 10.0, 3.0, 2.0
TAU2 = TAU3 = 0.005
V_NORM = 15160.0                    # ERRATA E7
# (dims, centres per dim, lo, hi, sigma, Gamma, eta): section VII.a with ERRATA E7
PAPER_NETS = {
    "gf1": (3, 3, -1.0, 1.0, 3.0, 50.0, 0.001),   # (33), eta_1
    "g1": (1, 5, -3.0, 3.0, 2.0, 50.0, 0.001),    # (34), eta_2
    "gf3": (4, 3, -1.0, 1.0, 6.0, 50.0, 0.001),   # (46), eta_3
    "g3": (1, 5, 0.0, 0.8, 6.0, 50.0, 0.001),     # (47), eta_4
}
# The brief's sample: gamma, theta_p, q [rad, rad, rad/s], V [ft/s], y_r, y_r_dot [rad, rad/s]
SAMPLE = (0.002, 0.033, 0.001, 15060.0, 0.01, 0.001)
RTOL = 1e-12


class RefDSC:
    """Eqs (30)-(50) step by step, as printed (plus the ERRATA resolutions named in the module doc)."""

    def __init__(self, weight_init: str) -> None:
        self.nets = {k: RefNet(*v) for k, v in PAPER_NETS.items()}
        self.weight_init = weight_init
        self.first = True
        self.z2 = self.z3 = 0.0

    def step(self, gamma, theta, q, V, y_r, y_r_dot, adapt=True) -> dict:
        n = self.nets
        vn = V / V_NORM
        n["gf1"].basis([gamma, theta, vn])
        n["g1"].basis([vn])
        n["gf3"].basis([gamma, theta, q, vn])
        n["g3"].basis([vn])
        if self.first and self.weight_init == "trim":                  # ERRATA E10
            n["gf1"].min_norm(-theta)
            n["gf3"].min_norm(-DE_TRIM)
        S1 = gamma - y_r                                                # (30)
        xbar2 = -n["gf1"].out() + n["g1"].out() * y_r_dot - ALPHA1 * S1   # (35) with (33), (34)
        if self.first:
            self.z2 = xbar2                                             # z2(0) = xbar2(0), (38)
        z2_dot = (xbar2 - self.z2) / TAU2                               # (38), (53)
        S2 = theta - self.z2                                            # (39)
        xbar3 = -ALPHA2 * S2 + z2_dot                                   # (41)
        if self.first:
            self.z3 = xbar3                                             # z3(0) = xbar3(0), (42)
        z3_dot = (xbar3 - self.z3) / TAU3                               # (42), (53)
        S3 = q - self.z3                                                # (43)
        dE = -n["gf3"].out() + n["g3"].out() * z3_dot - ALPHA3 * S3      # (48) with (46), (47)
        if adapt:
            n["gf1"].euler(S1, DT)                                      # (36)
            n["g1"].euler(-S1 * y_r_dot, DT)                            # (37)
            n["gf3"].euler(S3, DT)                                      # (49)
            n["g3"].euler(-S3 * z3_dot, DT)                             # (50)
        self.z2 += (1.0 - math.exp(-DT / TAU2)) * (xbar2 - self.z2)     # (38), exact
        self.z3 += (1.0 - math.exp(-DT / TAU3)) * (xbar3 - self.z3)     # (42), exact
        self.first = False
        return {"dE": dE, "S1": S1, "S2": S2, "S3": S3, "xbar2": xbar2, "xbar3": xbar3,
                "z2_dot": z2_dot, "z3_dot": z3_dot, "z2": self.z2, "z3": self.z3}


def make(weight_init: str = "trim") -> DSCController:
    return DSCController(DSCConfig(weight_init=weight_init), DT, DE_TRIM)


def trajectory(k: int) -> tuple:
    """A smooth, non-trivial input sequence starting at SAMPLE (every term of (35)-(50) active)."""
    g, th, q, V, yr, yrd = SAMPLE
    return (g + 3e-4 * k - 2e-5 * k * k, th - 2e-4 * k + 3e-5 * k * k, q - 4e-4 * k, V + 0.7 * k,
            yr + 1e-6 * k, yrd + 1e-4 * k)


def assert_matches(c: DSCController, dE: float, ref: RefDSC, r: dict, what: str) -> None:
    got = {"dE": dE, "S1": c.S1, "S2": c.S2, "S3": c.S3, "xbar2": c.xbar2, "xbar3": c.xbar3,
           "z2_dot": c.z2_dot, "z3_dot": c.z3_dot, "z2": c.z2, "z3": c.z3}
    for k, v in r.items():
        assert got[k] == pytest.approx(v, rel=RTOL, abs=1e-15), f"{what}: {k}"
    for k, net in c.networks().items():
        expected = ref.nets[k].theta
        np.testing.assert_allclose(net.theta, expected, rtol=RTOL,
                                   atol=RTOL * float(np.max(np.abs(expected))), err_msg=f"{what}: theta_{k}")


def test_dsc_defaults_are_the_section_VII_a_design_with_E7():
    cfg = DSCConfig()
    assert (cfg.alpha1, cfg.alpha2, cfg.alpha3, cfg.tau2_s, cfg.tau3_s) == (ALPHA1, ALPHA2, ALPHA3, TAU2, TAU3)
    assert cfg.V_norm_fps == V_NORM and cfg.weight_init == "trim"
    for k, v in PAPER_NETS.items():
        n = getattr(cfg, k)
        assert (n.dims, n.centres_per_dim, n.lo, n.hi, n.sigma, n.gain, n.leakage) == v, k


def test_dsc_network_bases_are_eq_27_on_the_E7_grids_with_normalised_V():
    """(33), (34), (46), (47): each network's xi is (27) of (gamma, theta, V/V_n), (V/V_n),
    (gamma, theta, q, V/V_n), (V/V_n) on its even grid."""
    c, ref = make("zero"), RefDSC("zero")
    dsc_step(c, *SAMPLE)
    ref.step(*SAMPLE)
    for k, net in c.networks().items():
        assert net.size == len(ref.nets[k].centres)
        np.testing.assert_allclose(net.xi, ref.nets[k].xi, rtol=RTOL, atol=0, err_msg=k)


def test_dsc_first_step_zero_weights_eqs_30_to_50():
    """One step from theta^ = 0 ("zero", as printed): S1 (30), xbar2 (35), z2(0) = xbar2(0) and
    z2_dot = 0 (38), S2 (39), xbar3 (41), z3(0) = xbar3(0) (42), S3 (43), dE (48), the filters
    advanced exactly and the weights after one Euler step of (36), (37), (49), (50)."""
    c, ref = make("zero"), RefDSC("zero")
    dE = dsc_step(c, *SAMPLE)
    r = ref.step(*SAMPLE)
    assert_matches(c, dE, ref, r, "step 0")
    # The hand numbers of this sample: all networks read 0, so the law reduces to the gains.
    gamma, theta, q, _, y_r, _ = SAMPLE
    S1 = gamma - y_r
    S2 = theta + ALPHA1 * S1
    S3 = q + ALPHA2 * S2
    assert (c.S1, c.S2, c.S3) == pytest.approx((S1, S2, S3), rel=1e-14)
    assert c.z2_dot == 0.0 and c.z3_dot == 0.0
    assert dE == pytest.approx(-ALPHA3 * S3, rel=1e-14)
    assert c.xbar2 == pytest.approx(-ALPHA1 * S1, rel=1e-14)
    assert c.z2 == pytest.approx(c.xbar2, rel=1e-14)  # the filter starts on its input: no transient


def test_dsc_first_step_trim_warm_start_E10():
    """"trim": gf1 gets the least-norm weights with theta_gf1^T xi = -theta and gf3 those with
    -dE_trim; g1, g3 start at 0; then (30)-(50) as printed: dE(0) = dE_trim - alpha3 S3(0)."""
    c, ref = make("trim"), RefDSC("trim")
    gamma, theta, q, V, y_r, y_r_dot = SAMPLE
    dE = dsc_step(c, *SAMPLE)
    r = ref.step(*SAMPLE)
    assert_matches(c, dE, ref, r, "step 0")
    # xbar2(0) = theta + 0 - alpha1 S1 and so S2(0) = alpha1 S1(0) - no pitch kick from the networks
    assert c.xbar2 == pytest.approx(theta - ALPHA1 * (gamma - y_r), rel=RTOL)
    assert c.S2 == pytest.approx(ALPHA1 * (gamma - y_r), rel=1e-10)
    assert dE == pytest.approx(DE_TRIM - ALPHA3 * c.S3, rel=RTOL)


def test_dsc_warm_start_weights_are_the_least_norm_solution_E10():
    """Before the first adaptation: theta_gf1 = -theta xi / ||xi||^2 (the least-norm solution of
    theta^T xi = -theta), theta_gf3 likewise for -dE_trim; differs from "zero" only in gf1, gf3."""
    trim, zero = make("trim"), make("zero")
    for c in (trim, zero):
        c.frozen = True  # look at the initial weights themselves
        dsc_step(c, *SAMPLE)
    ref = RefDSC("trim")
    ref.step(*SAMPLE, adapt=False)
    for k in ("gf1", "gf3"):
        net = trim.networks()[k]
        np.testing.assert_allclose(net.theta, ref.nets[k].theta, rtol=RTOL, atol=0)
        assert float(net.theta @ net.xi) == pytest.approx(-SAMPLE[1] if k == "gf1" else -DE_TRIM, rel=RTOL)
        assert not np.any(zero.networks()[k].theta)
    for k in ("g1", "g3"):
        assert not np.any(trim.networks()[k].theta) and not np.any(zero.networks()[k].theta)


@pytest.mark.parametrize("weight_init", ["trim", "zero"])
def test_dsc_eight_steps_match_eqs_30_to_50(weight_init):
    """Eight steps along a moving sample: every signal of (30)-(53) and every weight of (36), (37),
    (49), (50) after each step, with z2_dot, z3_dot and y_r_dot non-zero (all four laws active)."""
    c, ref = make(weight_init), RefDSC(weight_init)
    for k in range(8):
        u = trajectory(k)
        dE = dsc_step(c, *u)
        r = ref.step(*u)
        assert_matches(c, dE, ref, r, f"step {k}")
    assert abs(c.z2_dot) > 1e-3 and abs(c.z3_dot) > 1e-3  # the filters were really exercised


def test_dsc_frozen_stops_the_update_laws_but_not_the_filters_38_42():
    """frozen: theta^ held (safe mode), z2, z3 keep running. With the sample held after a step the
    frozen xbar2 is constant, so z2 must follow the exact solution of (38), not Euler's."""
    c, ref = make("trim"), RefDSC("trim")
    dsc_step(c, *SAMPLE)
    ref.step(*SAMPLE)
    c.frozen = True
    held = {k: n.theta.copy() for k, n in c.networks().items()}
    u = trajectory(3)
    dE = dsc_step(c, *u)
    r = ref.step(*u, adapt=False)
    assert_matches(c, dE, ref, r, "frozen step")
    xbar2, z2_0 = c.xbar2, r["z2"]
    for k in range(1, 40):
        dE = dsc_step(c, *u)
        r = ref.step(*u, adapt=False)
        assert_matches(c, dE, ref, r, f"frozen step +{k}")
        assert c.xbar2 == pytest.approx(xbar2, rel=RTOL)
        assert c.z2 == pytest.approx(xbar2 + (z2_0 - xbar2) * math.exp(-k * DT / TAU2), rel=1e-11)
    for k, n in c.networks().items():
        assert np.array_equal(n.theta, held[k]), k
    c.frozen = False
    dsc_step(c, *u)
    assert not np.array_equal(c.gf1.theta, held["gf1"])  # adaptation resumes


def test_dsc_state_round_trip_continues_bit_identically():
    """state() / set_state(restart_filters=False): the weights of (36), (37), (49), (50) and the
    filter states of (38), (42); a second controller continues exactly."""
    a = make("trim")
    for k in range(5):
        dsc_step(a, *trajectory(k))
    d = a.state()
    b = make("trim")
    b.set_state(d, restart_filters=False)
    for k in range(5, 10):
        u = trajectory(k)
        assert dsc_step(b, *u) == dsc_step(a, *u)
        assert (b.z2, b.z3, b.S3) == (a.z2, a.z3, a.S3)
    for k, n in a.networks().items():
        assert np.array_equal(b.networks()[k].theta, n.theta)
    assert not np.array_equal(d["theta_gf3"], a.gf3.theta)  # state() is a copy, not a view


def test_dsc_set_state_restart_filters_reinitialises_z2_z3_and_keeps_the_weights():
    """set_state(restart_filters=True): the next sample re-starts (38), (42) with z2 = xbar2,
    z3 = xbar3 (z2_dot = z3_dot = 0), from the restored weights, with no warm start over them."""
    a = make("trim")
    for k in range(6):
        dsc_step(a, *trajectory(k))
    d = a.state()
    b = make("trim")
    b.set_state(d)
    ref = RefDSC("zero")          # "zero": no warm start on the first reference step
    for k, net in ref.nets.items():
        net.theta = d[f"theta_{k}"].copy()
    u = trajectory(12)            # a sample away from the checkpoint's
    dE = dsc_step(b, *u)
    r = ref.step(*u)
    assert_matches(b, dE, ref, r, "restart")
    assert b.z2_dot == 0.0 and b.z3_dot == 0.0
    assert b.S2 == pytest.approx(u[1] - b.xbar2, rel=RTOL)


def test_dsc_surfaces_vanish_on_an_exactly_known_chain_of_integrators():
    """Closed loop on gamma' = theta_p, theta_p' = q, q' = g3 dE (f1 = f3 = 0, g1 = 1 in (25); g3 the
    vehicle's trim value rho0 V^2 S0 c0 c_e / (2 I0) = 3.32 of (26)), integrated exactly (ZOH) at
    1 kHz, holding y_r = 0.01 from rest with zero weights. The only equilibrium of (35)-(50) has
    S1 = S2 = S3 = 0 (there theta_gf1 = S1 xi / eta_1 and dE = 0), so the surfaces (30), (39), (43)
    must decay to 0 and gamma reach y_r. (With g3 = 1 instead, the sigma-modified loop converges to
    ~2e-5 and then slowly diverges as g3^ leaks away: not asserted here, see the report.)"""
    g3 = 0.5 * 0.24325e-4 * 15060.0 ** 2 * 3603.0 * 80.0 * 0.0292 / 7.0e6
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    B = np.array([[0.0], [0.0], [g3]])
    M = expm(np.block([[A, B], [np.zeros((1, 4))]]) * DT)
    Ad, Bd = M[:3, :3], M[:3, 3]
    c = make("zero")
    x = np.zeros(3)
    y_r = 0.01
    window_max = []
    for k in range(6000):
        dE = dsc_step(c, x[0], x[1], x[2], 15060.0, y_r, 0.0)
        x = Ad @ x + Bd * dE
        if k % 1000 == 0:
            window_max.append(0.0)
        window_max[-1] = max(window_max[-1], abs(c.S1), abs(c.S2), abs(c.S3))
    assert window_max[0] < 0.5                                    # a bounded transient ...
    assert all(b < 0.3 * a for a, b in zip(window_max[1:], window_max[2:]))  # ... then a steady decay
    assert window_max[-1] < 1e-6
    assert x[0] == pytest.approx(y_r, abs=1e-7) and abs(x[1]) < 1e-6 and abs(x[2]) < 1e-6
