"""Compiled process and measurement models of the UKF (fcs.law.estimation.ukf_model), and filterpy's fx, hx.

The model's derivative is fcs.law.kernels.ukf_mean.derivative (the 1 kHz mean's), so the compiled sigma
points are those of the reference to the bit. These kernels are what the UKF's 50 Hz correction calls
(fcs.law.kernels.ukf_filter), loaded only by a flight computer with the UKF:
  - `heun(s, dt, dE, beta, w)`: UKFEstimator._coarse (propagate_heun), the centre, into w[W_Y];
  - `fx(s, dt, dE, beta, w)`: UKFEstimator._fx, a sigma point propagated over the interval by Heun
    (propagate_heun) around the fine 1 kHz mean: fine + (Heun(s) - centre), into w[W_OUT];
  - `hx(x, with_theta, delay_h, delay_theta, z)`: ukf_model.measurement into z, V, h, q (+ gyro bias)
    (, theta).
  - `healthy(x, P)`: UKFEstimator._healthy (finite, positive definite), twice per correction.
They write into arrays given (numba boxing a new array costs more than the arithmetic), and the work
array w holds the rest (W_* offsets: centre, fine mean, 1/tau, the onboard model's constants, scratch,
the result): two array arguments, not eight (0.1 us each, 21 sigma points twice per correction). The
caller hands filterpy copies (the slow task allocates; the 1 kHz path never calls them).
"""
from __future__ import annotations

import math

import numpy as np
from numba import boolean, float64, void

from fcs.law.kernels.kset import LAW
from fcs.law.kernels.smo import thrust_lbf
from fcs.law.kernels.ukf_mean import N_X, derivative

_VEC = float64[::1]
W_CENTRE, W_FINE, W_INV_TAU, W_OM, W_Y, W_TMP, W_OUT, N_WORK = 0, 10, 20, 25, 33, 43, 53, 63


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


@LAW.helper
def _heun_w(s, dt, dE, beta, w):
    _heun(s, dt, dE, beta, w[W_INV_TAU:W_INV_TAU + 5], w[W_OM:W_OM + 8], w[W_Y:W_Y + N_X], w[W_TMP:W_TMP + N_X])


@LAW.kernel(void(_VEC, float64, float64, float64, _VEC))
def heun(s, dt, dE, beta, w):
    """UKFEstimator._coarse: w[W_Y] = propagate_heun(s, dE, beta, dt) (the fine mean's coarse twin)."""
    _heun_w(s, dt, dE, beta, w)


@LAW.kernel(void(_VEC, float64, float64, float64, _VEC))
def fx(s, dt, dE, beta, w):
    """UKFEstimator._fx: w[W_OUT] = fine + (propagate_heun(s over dt) - centre)."""
    _heun_w(s, dt, dE, beta, w)
    for i in range(N_X):
        w[W_OUT + i] = w[W_FINE + i] + (w[W_Y + i] - w[W_CENTRE + i])


@LAW.kernel(void(_VEC, boolean, float64, float64, _VEC))
def hx(x, with_theta, delay_h, delay_theta, z):
    """ukf_model.measurement into z (3 or 4): [V, h, q + b_gyro (, theta + b_theta)], delays compensated
    to first order."""
    z[0] = x[0]
    z[1] = x[1] - delay_h * x[0] * math.sin(x[2])
    z[2] = x[4] + x[9]
    if with_theta:
        z[3] = x[2] + x[3] + x[8] - delay_theta * x[4]


@LAW.kernel(boolean(_VEC, float64[:, ::1]))
def healthy(x, P):
    """UKFEstimator._healthy: x and P finite and P positive definite (a Cholesky factorisation completes:
    every pivot positive, as LAPACK's dpotrf decides; the two can differ only for a P singular to within
    rounding, far from a working filter's)."""
    n = P.shape[0]
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    for i in range(n):
        for j in range(n):
            if not math.isfinite(P[i, j]):
                return False
    L = np.zeros((n, n))
    for j in range(n):
        d = P[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            v = P[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
    return True
