"""Every law block has one shape (fcs.law.control): `output` advances nothing, `advance` does.

Checked on the blocks' own state (state() and the attributes the next cycle reads), after a few cycles
so the filters, weights and compensating signals are all moving."""
from __future__ import annotations

import math

import numpy as np
import pytest

from block_steps import dsc_step, pi_step
from fcs.law.config import DSCConfig, PIConfig
from fcs.law.control.dsc import DSCController
from fcs.law.control.dsc_limited import LimitAwareDSC
from fcs.law.control.limited_filter import ElevatorLimiter
from fcs.law.control.pi_speed import PISpeedController
from fcs.law.flight_computer import G1_NOMINAL, G3_NOMINAL

DT, TRIM_DE = 0.001, -0.0106


def sample(k: int) -> tuple:
    """(gamma, theta, q, V, y_r, y_r') along a slow manoeuvre."""
    t = k * DT
    return 0.002 * math.sin(3 * t), 0.033 + 0.01 * math.sin(2 * t), 0.01 * math.cos(2 * t), 15060.0, 0.001, 0.003


def snapshot(c) -> dict:
    """The block's dynamics: weights, filters, compensating signals (not the last output's signals)."""
    d = {f"theta_{k}": n.theta.copy() for k, n in c.networks().items()}
    d["started"] = c.started
    if isinstance(c, LimitAwareDSC):
        d.update(f2=(c.f2.x, c.f2.x_dot), f3=(c.f3.x, c.f3.x_dot), xi=(c.xi1, c.xi2, c.xi3), drive=list(c._drive))
    else:
        d.update(z2=c.z2, z3=c.z3)
    return d


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k


@pytest.mark.parametrize("law", ["paper", "limit-aware"])
def test_a_dsc_output_advances_nothing_and_gives_the_same_twice(law):
    c = (DSCController(DSCConfig(), DT, TRIM_DE) if law == "paper"
         else LimitAwareDSC(DSCConfig(), DT, TRIM_DE, G1_NOMINAL, G3_NOMINAL))
    for k in range(50):
        dsc_step(c, *sample(k))
    before = snapshot(c)
    u = c.output(*sample(50))
    assert_same(snapshot(c), before)
    assert c.output(*sample(50)) == u
    c.advance(u)
    assert not np.array_equal(snapshot(c)["theta_gf1"], before["theta_gf1"])   # advance moves the weights


def test_a_restart_anchors_in_the_output_and_takes_effect_in_the_advance():
    c = DSCController(DSCConfig(), DT, TRIM_DE)
    for k in range(50):
        dsc_step(c, *sample(k))
    c.restart_filters()
    z2 = c.z2
    c.output(*sample(80))                      # a sample after a gap: the output re-anchors z2 on its lag ...
    assert c.z2 == z2 and c._reanchor          # ... the filter itself is untouched until the advance
    c.advance(0.0)
    assert not c._reanchor and c.z2 != z2


def test_the_pi_and_the_limiter_output_advance_nothing():
    pi = PISpeedController(PIConfig(), 0.1762)
    pi_step(pi, 15061.0, 15060.0, DT)
    i = pi.integral
    assert pi.output(15061.0, 15060.0) == pi.output(15061.0, 15060.0) and pi.integral == i
    pi.advance(DT)
    assert pi.integral > i
    lim = ElevatorLimiter(0.5, 1.0, DT, 0.0)
    assert lim.output(1.0) == lim.output(1.0) == pytest.approx(0.001) and lim.last == 0.0
    lim.advance(0.001)
    assert lim.output(1.0) == pytest.approx(0.002)
