"""Building blocks of the flight computer, one behaviour each, with injected time."""
import math

import numpy as np
import pytest
from scipy import signal

from fcs.law.config import DSCConfig, PIConfig, RBFConfig
from fcs.law.control.command_filter import ThirdOrderFilter
from fcs.law.control.flight_path import flight_path_demand
from fcs.law.control.pi_speed import PISpeedController
from fcs.law.control.rbf import grid_centres
from block_steps import pi_step
from rbf_reference import RBFNetwork


def test_command_filter_matches_the_continuous_step_response_exactly_at_the_samples():
    f = ThirdOrderFilter(0.125, 0.5, 0.001)
    f.reset(0.0)
    ys = []
    for _ in range(20000):
        ys.append(f.y)
        f.advance(1.0)
    t = np.arange(20000) * 0.001
    _, y_ref = signal.step(signal.lti([0.125], np.poly([-0.5, -0.5, -0.5])), T=t)
    assert np.max(np.abs(np.array(ys) - y_ref)) < 1e-9  # exact ZOH discretisation, not Euler


def test_command_filter_derivatives_are_consistent_and_dc_gain_is_one():
    f = ThirdOrderFilter(1.0, 1.0, 0.001)
    f.reset(15060.0)
    assert f.y == 15060.0 and f.y_dot == 0.0
    prev = f.y
    for _ in range(3000):
        f.advance(15160.0)
        assert abs((f.y - prev) / 0.001 - f.y_dot) < 0.05
        prev = f.y
    for _ in range(30000):
        f.advance(15160.0)
    assert f.y == pytest.approx(15160.0, abs=1e-6)


def test_flight_path_demand_is_eq_24():
    g, gdot = flight_path_demand(110000.0, 112000.0, 15060.0, 0.0, 0.0, 0.15)
    assert g == pytest.approx(math.asin(0.15 * 2000.0 / 15060.0))
    assert gdot == pytest.approx(0.0)
    _, gdot = flight_path_demand(110000.0, 110000.0, 15060.0, 0.01, 0.0, 0.15)
    assert gdot == pytest.approx(-0.15 * math.sin(0.01))  # climbing closes the error


def test_pi_integrates_speed_error_in_fps_from_trim_throttle():
    pi = PISpeedController(PIConfig(), 0.1762)
    u = pi_step(pi, 15061.0, 15060.0, 0.001)
    assert u == pytest.approx(0.1762 + 0.6)
    assert pi.integral == pytest.approx(0.1762 + 0.8 * 0.001)


def test_pi_anti_windup_holds_the_integrator_while_saturated():
    pi = PISpeedController(PIConfig(throttle_max=1.0), 0.1762)
    for _ in range(1000):
        u = pi_step(pi, 16000.0, 15060.0, 0.001)  # 940 ft/s error: saturates at once
    assert u == 1.0 and pi.saturated
    assert pi.integral == pytest.approx(0.1762)
    u = pi_step(pi, 15059.9, 15060.0, 0.001)  # the error reverses: integrates again at once
    assert not pi.saturated and pi.integral < 0.1762


def test_pi_frozen_holds_the_integrator():
    pi = PISpeedController(PIConfig(), 0.1762)
    pi.frozen = True
    pi_step(pi, 15070.0, 15060.0, 0.001)
    assert pi.integral == 0.1762


def test_rbf_basis_is_eq_27_on_an_even_grid():
    cfg = RBFConfig(3, 3, -1.0, 1.0, 3.0, 50.0, 0.001)
    net = RBFNetwork(cfg)
    assert net.size == 27
    c = grid_centres(3, 3, -1.0, 1.0)
    assert set(np.unique(c)) == {-1.0, 0.0, 1.0}
    x = np.array([0.03, 0.05, 0.99])
    net.x[:] = x
    xi = net.basis().copy()
    ref = np.exp(-np.sum((x - c) ** 2, axis=1) / (2 * 9.0)) / (math.sqrt(2 * math.pi) * 3.0)
    assert np.allclose(xi, ref, rtol=1e-12, atol=0)


def test_rbf_adapt_is_the_sigma_modified_gradient_law():
    net = RBFNetwork(RBFConfig(1, 5, -3.0, 3.0, 2.0, 50.0, 0.001))
    net.x[0] = 0.99
    net.basis()
    net.theta[:] = 1.0
    xi = net.xi.copy()
    net.adapt(0.2, 0.001)
    assert np.allclose(net.theta, 1.0 + 0.001 * 50.0 * (0.2 * xi - 0.001 * 1.0), rtol=1e-14)


def test_rbf_min_norm_output_reproduces_the_target():
    net = RBFNetwork(DSCConfig().gf3)
    net.x[:] = [0.0, 0.0312, 0.0, 0.993]
    net.basis()
    net.set_min_norm_output(0.006946)
    assert net.output() == pytest.approx(0.006946, rel=1e-12)


def test_the_bank_computes_each_network_exactly_like_the_reference():
    from fcs.law.config import SMOConfig
    from fcs.law.control.rbf_bank import RBFBank
    cfgs = [DSCConfig().gf1, DSCConfig().g1, DSCConfig().gf3, DSCConfig().g3, SMOConfig().qc]
    bank = RBFBank(cfgs, 0.001)
    refs = [RBFNetwork(c) for c in cfgs]
    rng = np.random.default_rng(3)
    for _ in range(50):
        bank.x[:] = rng.normal(0.0, 0.3, bank.x.shape)
        for ref, net in zip(refs, bank.nets):
            ref.x[:] = net.x
            ref.basis()
        bank.basis()
        out = bank.outputs()
        scales = rng.normal(0.0, 0.01, len(cfgs))
        bank.s[:] = scales
        for b, (ref, net) in enumerate(zip(refs, bank.nets)):
            assert np.allclose(net.xi, ref.xi, rtol=1e-12, atol=1e-15)
            assert out[b] == pytest.approx(ref.output(), rel=1e-12, abs=1e-15)
            ref.adapt(float(scales[b]), 0.001)
        bank.adapt()
        for ref, net in zip(refs, bank.nets):
            assert np.allclose(net.theta, ref.theta, rtol=1e-12, atol=1e-15)


def test_the_tabulated_zoh_of_the_papers_filters_is_scipys_within_a_few_ulp():
    """fcs.law.control.zoh_table holds what scipy.linalg.expm gives (regenerate it with zoh_discretise
    if a filter or the loop rate of the paper's configuration changes). The table is the reference: it
    is what the law flies on every machine. scipy's expm itself goes through the host's BLAS kernels,
    which round differently on different CPUs (on the AVX2 EPYC of 2026-12-21, 3 of the 18 entries of
    the altitude filter differ from the table, made on an earlier host, in the last bit): so 4 ulp."""
    from fcs.law.config import FcsConfig
    from fcs.law.control.command_filter import zoh_discretise
    from fcs.law.control.zoh_table import ZOH
    cfg = FcsConfig()
    keys = {(f.gain, f.pole_radps, cfg.dt_s) for f in (cfg.altitude_filter, cfg.speed_filter)}
    assert keys <= set(ZOH)
    for key, table in ZOH.items():
        got = zoh_discretise(*key)
        for a, b in zip(got, table):
            np.testing.assert_array_max_ulp(np.array(a, dtype=float), np.array(b, dtype=float), maxulp=4)
