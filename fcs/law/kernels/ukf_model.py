"""The UKF's coarse process model compiled (fcs.law.estimation.ukf_model.propagate_heun): what its
correction (fcs.law.kernels.ukf_correct) propagates the centre and each sigma point with.

The model's derivative is fcs.law.kernels.ukf_mean.derivative (the 1 kHz mean's), so the propagated
points are those of the reference to the bit. The work array w holds the rest (W_* offsets: centre,
fine mean, 1/tau, the onboard model's constants, scratch, the result).
"""
from __future__ import annotations

import math

from fcs.law.kernels.kset import LAW
from fcs.law.kernels.smo import thrust_lbf
from fcs.law.kernels.ukf_mean import N_X, derivative

W_CENTRE, W_FINE, W_INV_TAU, W_OM, W_Y, W_TMP, N_WORK = 0, 10, 20, 25, 33, 43, 53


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
