"""Compiled process and measurement models of the UKF (fcs.law.estimation.ukf_model), and filterpy's fx, hx.

The model's derivative is fcs.law.kernels.ukf_mean.derivative (the 1 kHz mean's), so the compiled sigma
points are those of the reference to the bit. These kernels are what the UKF's 50 Hz correction calls
(fcs.law.kernels.ukf_filter), loaded only by a flight computer with the UKF:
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
from fcs.law.kernels.smo import thrust_lbf
from fcs.law.kernels.ukf_mean import N_X, derivative

_VEC = float64[::1]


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
