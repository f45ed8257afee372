"""Compiled process and measurement models of the UKF (fcs.law.estimation.ukf_model), and filterpy's fx, hx.

`derivative` is ukf_model.derivative (the 10-state nominal model plus biases), the same operations in
the same order, so the compiled mean and sigma points are those of the reference to the bit. The
kernels are what the UKF's 50 Hz correction calls (fcs.law.kernels.ukf_filter):
  - `heun(s, dt, dE, beta, inv_tau, om, y, tmp)`: UKFEstimator._coarse (propagate_heun), the centre;
  - `fx(s, dt, dE, beta, centre, fine, inv_tau, om)`: UKFEstimator._fx, a sigma point propagated over the
    interval by Heun (propagate_heun) around the fine 1 kHz mean: fine + (Heun(s) - centre);
  - `hx(x, with_theta, delay_h, delay_theta)`: ukf_model.measurement, V, h, q (+ gyro bias) (, theta).
They write into arrays given (numba boxing a new array costs more than the arithmetic); the caller
hands filterpy copies (the slow task allocates; the 1 kHz path never calls them).
"""
from __future__ import annotations

import math

from numba import boolean, float64, void

from fcs.law.kernels.kset import LAW
from fcs.law.kernels.smo import q_dot_nominal, thrust_lbf

N_X = 10
_VEC = float64[::1]


@LAW.helper
def derivative(x, i, dE, T, om, inv_tau):
    """dx/dt of the 10-state model at x[i:i+10] (ukf_model.derivative), as a tuple."""
    V, h, g, a, q = x[i], x[i + 1], x[i + 2], x[i + 3], x[i + 4]
    scale = 1.0 + x[i + 5]
    r = h + om[1]
    qbar_S = om[7] * V * V
    sg, cg = math.sin(g), math.cos(g)
    drag = qbar_S * (0.6450 * a * a + 0.0043378 * a + 0.003772)               # (13)
    lift = qbar_S * 0.6203 * a                                                # (12)
    gdot = (scale * (lift + T * math.sin(a)) / (om[2] * V)
            - (om[0] - V * V * r) * cg / (V * r * r) + x[i + 6])
    return (scale * (T * math.cos(a) - drag) / om[2] - om[0] * sg / (r * r),
            V * sg,
            gdot,
            q - gdot,
            q_dot_nominal(om, V, a, q, dE) + x[i + 7],
            -x[i + 5] * inv_tau[0],
            -x[i + 6] * inv_tau[1],
            -x[i + 7] * inv_tau[2],
            -x[i + 8] * inv_tau[3],
            -x[i + 9] * inv_tau[4])


@LAW.helper
def _heun(s, dt, dE, beta, inv_tau, om, y, tmp):
    """propagate_heun: y = s after dt with dE and the engine's beta held (ceil(dt / 20 ms) Heun steps)."""
    substeps = max(1, int(math.ceil(dt / 0.02 - 1e-9)))
    h = dt / substeps
    for i in range(N_X):
        y[i] = s[i]
    for _ in range(substeps):
        k1 = derivative(y, 0, dE, thrust_lbf(om, y[0], beta), om, inv_tau)
        for i in range(N_X):
            tmp[i] = y[i] + h * k1[i]
        k2 = derivative(tmp, 0, dE, thrust_lbf(om, tmp[0], beta), om, inv_tau)
        for i in range(N_X):
            y[i] += 0.5 * h * (k1[i] + k2[i])


@LAW.kernel(void(_VEC, float64, float64, float64, _VEC, _VEC, _VEC, _VEC))
def heun(s, dt, dE, beta, inv_tau, om, y, tmp):
    """UKFEstimator._coarse: y = propagate_heun(s, dE, beta, dt) (the fine mean's coarse twin); tmp: scratch."""
    _heun(s, dt, dE, beta, inv_tau, om, y, tmp)


@LAW.kernel(void(_VEC, float64, float64, float64, _VEC, _VEC, _VEC, _VEC, _VEC, _VEC, _VEC))
def fx(s, dt, dE, beta, centre, fine, inv_tau, om, y, tmp, out):
    """UKFEstimator._fx: out = fine + (propagate_heun(s over dt) - centre); y, tmp: scratch (10 each)."""
    _heun(s, dt, dE, beta, inv_tau, om, y, tmp)
    for i in range(N_X):
        out[i] = fine[i] + (y[i] - centre[i])


@LAW.kernel(void(_VEC, boolean, float64, float64, _VEC))
def hx(x, with_theta, delay_h, delay_theta, z):
    """ukf_model.measurement into z (3 or 4): [V, h, q + b_gyro (, theta + b_theta)], delays compensated
    to first order."""
    z[0] = x[0]
    z[1] = x[1] - delay_h * x[0] * math.sin(x[2])
    z[2] = x[4] + x[9]
    if with_theta:
        z[3] = x[2] + x[3] + x[8] - delay_theta * x[4]
