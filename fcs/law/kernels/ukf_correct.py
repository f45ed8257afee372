"""The UKF's 50 Hz correction compiled: filterpy's predict and update of UKFEstimator.correct, one call.

The reference (fcs.law.estimation.ukf.UKFEstimator.correct) runs filterpy 2.0's UnscentedKalmanFilter
with Merwe's scaled sigma points; this is the same filter, transcribed, on the compiled flight
computer's buffer (fcs.law.kernels.layout) and on filterpy's own x and P (updated in place):
  1. the interval's checks: nothing propagated -> nothing to do; x or P not finite or not positive
     definite -> re-initialise (ukf_mean._covariance_reset);
  2. predict over T = n dt: sigma points x +- columns of chol((lambda + n) P), each propagated by fx
     (Heun around the fine 1 kHz mean, fcs.law.kernels.ukf_model), the unscented transform plus
     Q = diag(process_noise_diag(T));
  3. the sigma points drawn again from the prior (filterpy 2.0 does), hx of each, the measurement's
     unscented transform plus R (variances over the sample counts), the cross covariance, the gain
     K = Pxz S^-1, x += K (z - zp), P -= K S K^T; skipped when frozen (safe mode) or without samples;
  4. P symmetrised, checked again, the interval cleared, the new mean blended into the output
     (OutputBlend.add), or re-initialised when the result is not healthy.
Every array is given (`CorrectionWork`): nothing is allocated. The sums run in a fixed order where
numpy's BLAS and LAPACK choose theirs, so it agrees with filterpy to rounding (tests/fcs/law:
the kernels' agreement tests), not to the bit. 10-30 us a correction against filterpy's 500-1400 us
(docs/timing.md, "The UKF's correction").
"""
from __future__ import annotations

import math

import numpy as np
from numba import float64, int64

from fcs.law.kernels.kset import LAW
from fcs.law.kernels.layout import OFF
from fcs.law.kernels.ukf_mean import N_X, _covariance_reset
from fcs.law.estimation.onboard_model import (CBAR0_FT, CE0, CT_SLOPE, HALF_RHO_S, I0_SLUGFT2, M0_SLUG,
                                              MU_FT3_S2, R_EARTH_FT)
from fcs.law.kernels.ukf_model import N_WORK, W_CENTRE, W_FINE, W_INV_TAU, W_OM, W_Y, _heun_w

N_SIG = 2 * N_X + 1
RC_NOTHING, RC_CORRECTED, RC_RESET_BEFORE, RC_RESET_AFTER = 0, 1, 2, 3
# the constants array c: dt, lambda + n, R variances (4), process variance rates (5), parameter
# variances (5), parameter time constants (5), the h and theta delays
C_DT, C_LAMN, C_R, C_PROC, C_BVAR, C_TAU, C_DH, C_DTH, N_C = 0, 1, 2, 6, 11, 16, 21, 22, 23

_XF, _FROZEN, _MEAN = OFF["estimator.xf"], OFF["estimator.frozen"], OFF["k.ukf_reset_mean"]
_RES, _NRES, _NTH, _NPROP = (OFF[f"estimator._iv.{n}"] for n in ("res", "n_res", "n_theta", "n_prop"))
_SUM_DE, _SUM_B = OFF["estimator._iv.sum_dE"], OFF["estimator._iv.sum_beta"]
_OFF, _DEC, _TICKS, _BLEND = OFF["estimator._blend.off"], OFF["estimator._blend._dec"], OFF["estimator._blend.ticks"], \
    OFF["p.ukf_blend_steps"]

_V, _M = float64[::1], float64[:, ::1]


@LAW.helper
def _finite(x, P):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    for i in range(P.shape[0]):
        for j in range(P.shape[1]):
            if not math.isfinite(P[i, j]):
                return False
    return True


@LAW.helper
def _cholesky(A, scale, L):
    """L (lower) with L L^T = scale * A; False if a pivot is not positive (LAPACK dpotrf's verdict)."""
    n = A.shape[0]
    for j in range(n):
        d = scale * A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            v = scale * A[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
        for i in range(j):
            L[i, j] = 0.0
    return True


@LAW.helper
def _healthy(x, P, L):
    return _finite(x, P) and _cholesky(P, 1.0, L)


@LAW.helper
def _sigma_points(x, P, lam_n, L, sig):
    """Merwe's points: x, then x + column k of chol((lambda + n) P), then x - it (filterpy's order)."""
    if not _cholesky(P, lam_n, L):
        return False
    for i in range(N_X):
        sig[0, i] = x[i]
    for k in range(N_X):
        for i in range(N_X):
            sig[k + 1, i] = x[i] + L[i, k]
            sig[N_X + k + 1, i] = x[i] - L[i, k]
    return True


@LAW.helper
def _transform(pts, m, wm, wc, mean, cov):
    """The unscented transform of the first m columns of pts: mean, and the weighted outer products
    of the deviations into cov[:m, :m] (the noise is added by the caller)."""
    for j in range(m):
        s = 0.0
        for i in range(N_SIG):
            s += wm[i] * pts[i, j]
        mean[j] = s
    for a in range(m):
        for c in range(m):
            s = 0.0
            for i in range(N_SIG):
                s += wc[i] * (pts[i, a] - mean[a]) * (pts[i, c] - mean[c])
            cov[a, c] = s


@LAW.helper
def _invert(S, m, Si, T):
    """Si = S^-1 of the m x m S (Gauss-Jordan with partial pivoting); False if singular."""
    for i in range(m):
        for j in range(m):
            T[i, j] = S[i, j]
            Si[i, j] = 1.0 if i == j else 0.0
    for c in range(m):
        p = c
        for r in range(c + 1, m):
            if abs(T[r, c]) > abs(T[p, c]):
                p = r
        if not abs(T[p, c]) > 0.0:
            return False
        if p != c:
            for j in range(m):
                T[c, j], T[p, j] = T[p, j], T[c, j]
                Si[c, j], Si[p, j] = Si[p, j], Si[c, j]
        d = T[c, c]
        for j in range(m):
            T[c, j] /= d
            Si[c, j] /= d
        for r in range(m):
            if r != c:
                f = T[r, c]
                if f != 0.0:
                    for j in range(m):
                        T[r, j] -= f * T[c, j]
                        Si[r, j] -= f * Si[c, j]
    return True


@LAW.helper
def _reset(b, x, P, P0):
    """UKFEstimator._covariance_reset: the mean from the last good measurement, P0."""
    _covariance_reset(b)
    for i in range(N_X):
        x[i] = b[_MEAN + i]
        for j in range(N_X):
            P[i, j] = P0[i, j]


@LAW.helper
def _predict(x, P, c, wm, wc, T, dE, beta, w, L, sig, sf):
    """filterpy predict: x, P <- the unscented transform of fx(sigma points) plus Q."""
    if not _sigma_points(x, P, c[C_LAMN], L, sig):
        return False
    for i in range(N_SIG):
        _heun_w(sig[i], T, dE, beta, w)
        for j in range(N_X):
            sf[i, j] = w[W_FINE + j] + (w[W_Y + j] - w[W_CENTRE + j])
    _transform(sf, N_X, wm, wc, x, P)
    for i in range(5):                                             # process_noise_diag
        P[i, i] += c[C_PROC + i] * T
    for i in range(5):
        P[5 + i, 5 + i] += c[C_BVAR + i] * (1.0 - math.exp(-2.0 * T / c[C_TAU + i]))
    return True


@LAW.helper
def _update(b, x, P, c, wm, wc, L, sig, sh, S, w2):
    """filterpy update with the interval's averaged measurement: z = h(prior) + mean residual."""
    nr, nth = b[_NRES], b[_NTH]
    m = 4 if nth > 0 else 3
    if not _sigma_points(x, P, c[C_LAMN], L, sig):
        return False
    dh, dth = c[C_DH], c[C_DTH]
    for i in range(N_SIG):                                         # hx (ukf_model.measurement)
        s = sig[i]
        sh[i, 0] = s[0]
        sh[i, 1] = s[1] - dh * s[0] * math.sin(s[2])
        sh[i, 2] = s[4] + s[9]
        if m == 4:
            sh[i, 3] = s[2] + s[3] + s[8] - dth * s[4]
    zp, Si, Tm, Pxz, K = w2[0], w2[1:5], w2[5:9], w2[9:19], w2[19:29]
    _transform(sh, m, wm, wc, zp[:4], S)
    f = b[_XF:_XF + N_X]                                           # the prior: the fine mean
    z0 = f[0] + b[_RES] / nr
    z1 = f[1] - dh * f[0] * math.sin(f[2]) + b[_RES + 1] / nr
    z2 = f[4] + f[9] + b[_RES + 2] / nr
    S[0, 0] += c[C_R] / nr
    S[1, 1] += c[C_R + 1] / nr
    S[2, 2] += c[C_R + 2] / nr
    y = (z0 - zp[0], z1 - zp[1], z2 - zp[2], 0.0)
    if m == 4:
        z3 = f[2] + f[3] + f[8] - dth * f[4] + b[_RES + 3] / nth
        S[3, 3] += c[C_R + 3] / nth
        y = (y[0], y[1], y[2], z3 - zp[3])
    if not _invert(S, m, Si, Tm):
        return False
    for a in range(N_X):                                           # cross covariance
        for k in range(m):
            s = 0.0
            for i in range(N_SIG):
                s += wc[i] * (sig[i, a] - x[a]) * (sh[i, k] - zp[k])
            Pxz[a, k] = s
    for a in range(N_X):                                           # K = Pxz S^-1
        for k in range(m):
            s = 0.0
            for j in range(m):
                s += Pxz[a, j] * Si[j, k]
            K[a, k] = s
    for a in range(N_X):
        s = 0.0
        for k in range(m):
            s += K[a, k] * y[k]
        x[a] += s
    for a in range(N_X):                                           # P -= K S K^T (KS into Pxz)
        for k in range(m):
            s = 0.0
            for j in range(m):
                s += K[a, j] * S[j, k]
            Pxz[a, k] = s
    for a in range(N_X):
        for d in range(N_X):
            s = 0.0
            for k in range(m):
                s += Pxz[a, k] * K[d, k]
            P[a, d] -= s
    return True


@LAW.kernel(int64(_V, _V, _M, _M, _V, _V, _V, _V, _M, _M, _M, _M, _M, _M))
def ukf_correct(b, x, P, P0, c, wm, wc, w, L, sig, sf, sh, S, w2):
    """UKFEstimator.correct on the buffer b and filterpy's x, P (in place): RC_NOTHING (nothing
    propagated), RC_CORRECTED, RC_RESET_BEFORE (unhealthy before: re-initialised, not counted as a
    correction), RC_RESET_AFTER (corrected, then re-initialised)."""
    n = b[_NPROP]
    if n == 0:
        return RC_NOTHING
    if not _healthy(x, P, L):
        _reset(b, x, P, P0)
        return RC_RESET_BEFORE
    T = n * c[C_DT]
    dE, beta = b[_SUM_DE] / n, b[_SUM_B] / n
    _heun_w(x, T, dE, beta, w)                                     # the centre, and the fine mean
    for i in range(N_X):
        w[W_CENTRE + i] = w[W_Y + i]
        w[W_FINE + i] = b[_XF + i]
    ok = _predict(x, P, c, wm, wc, T, dE, beta, w, L, sig, sf)
    if ok and b[_NRES] > 0 and b[_FROZEN] == 0.0:
        ok = _update(b, x, P, c, wm, wc, L, sig, sh, S, w2)
    if ok:
        for i in range(N_X):
            for j in range(i + 1, N_X):
                s = 0.5 * (P[i, j] + P[j, i])
                P[i, j] = s
                P[j, i] = s
        ok = _healthy(x, P, L)
    b[_RES] = b[_RES + 1] = b[_RES + 2] = b[_RES + 3] = 0.0        # CorrectionInterval.clear
    b[_NRES] = b[_NTH] = b[_NPROP] = 0.0
    b[_SUM_DE] = b[_SUM_B] = 0.0
    if not ok:
        _reset(b, x, P, P0)
        return RC_RESET_AFTER
    finite = True                                                  # _apply(x, blend=blend_steps > 0)
    for i in range(N_X):
        if not math.isfinite(b[_XF + i]):
            finite = False
    if int(b[_BLEND]) > 0 and finite:                              # OutputBlend.add
        steps = max(1, int(b[_BLEND]))
        for i in range(5):
            b[_OFF + i] += x[i] - b[_XF + i]
            b[_DEC + i] = b[_OFF + i] / steps
        b[_TICKS] = steps
    else:
        for i in range(5):
            b[_OFF + i] = 0.0
        b[_TICKS] = 0.0
    for i in range(N_X):
        b[_XF + i] = x[i]
    return RC_CORRECTED


class CorrectionWork:
    """Every array ukf_correct needs, allocated once for one UKFEstimator (`est`, its tuning read)."""

    def __init__(self, est) -> None:
        pts = est.ukf.points_fn
        n = N_X
        self.c = np.zeros(N_C)
        self.c[C_DT], self.c[C_LAMN] = est.dt_s, pts.alpha ** 2 * (n + pts.kappa)
        nz = est.noise
        self.c[C_R:C_R + 4] = nz.R_var
        self.c[C_PROC:C_PROC + 5] = nz.proc_var
        self.c[C_BVAR:C_BVAR + 5] = nz.bias_var
        self.c[C_TAU:C_TAU + 5] = nz.tau
        self.c[C_DH], self.c[C_DTH] = nz.delay_h, nz.delay_theta
        self.wm, self.wc = np.ascontiguousarray(pts.Wm, np.float64), np.ascontiguousarray(pts.Wc, np.float64)
        self.P0 = np.ascontiguousarray(est.P0, np.float64)
        w = self.w = np.zeros(N_WORK)                 # fcs.law.kernels.ukf_model's work array
        w[W_INV_TAU:W_INV_TAU + 5] = nz.inv_tau
        w[W_OM:W_OM + 8] = (MU_FT3_S2, R_EARTH_FT, M0_SLUG, I0_SLUGFT2, CBAR0_FT, CE0, CT_SLOPE, HALF_RHO_S)
        self.L = np.zeros((n, n))
        self.sig, self.sf, self.sh = np.zeros((N_SIG, n)), np.zeros((N_SIG, n)), np.zeros((N_SIG, 4))
        self.S = np.zeros((4, 4))
        self.w2 = np.zeros((29, max(n, 4)))    # zp, S^-1 (4), Gauss-Jordan scratch (4), Pxz (10), K (10)
