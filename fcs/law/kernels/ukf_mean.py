"""Compiled 1 kHz part of the UKF estimator: the mean's propagation, the residual sums, the output blend.

Transcription of fcs.law.estimation.ukf.UKFEstimator (output, advance, sync and what they call:
`derivative` is ukf_model.derivative, the 10-state nominal model plus biases;
_propagate, _catch_up, _remember, the nominal engine, CorrectionInterval.add_sample / add_step,
OutputBlend.advance) for a flight computer (auto_correct off: filterpy's correction is the estimator
task), the same operations in the same order, on the buffer of fcs.law.kernels.layout. A mean that is
not physical (V <= 1 ft/s or NaN) re-initialises as _covariance_reset does, and `propagate` returns
True: the caller hands filterpy its new x and P (fcs.law.kernels.flight_computer).
"""
from __future__ import annotations

import math

from fcs.law.kernels.blocks import VALID_THETA, check_sample
from fcs.law.kernels.kset import LAW
from fcs.law.kernels.layout import OFF
from fcs.law.kernels.smo import q_dot_nominal, thrust_lbf

N_X = 10

VALID_SMO = 1 | 2 | 16                                    # fcs.law.records: V, h, q
_OM, _INV_TAU, _MEAS_Q = OFF["p.om"], OFF["p.ukf_inv_tau"], OFF["p.ukf_measured_q"]
_BLEND_STEPS, _DH, _DTH = OFF["p.ukf_blend_steps"], OFF["p.ukf_delay_h"], OFF["p.ukf_delay_theta"]
_ENGINE, _TRIM_A, _MAX_GAP, _DT = OFF["p.ukf_engine"], OFF["p.ukf_trim_alpha"], OFF["p.ukf_max_catch_up"], OFF["p.dt"]
_XF, _OFF, _DEC, _TICKS = (OFF[f"estimator.{n}"] for n in ("xf", "_blend.off", "_blend._dec", "_blend.ticks"))
_RES, _NRES, _NTH, _NPROP = (OFF[f"estimator._iv.{n}"] for n in ("res", "n_res", "n_theta", "n_prop"))
_SUM_DE, _SUM_B = OFF["estimator._iv.sum_dE"], OFF["estimator._iv.sum_beta"]
_BETA, _BETA_D, _D, _NEXT = (OFF[f"estimator.{n}"] for n in ("engine.beta", "engine.beta_dot", "_d", "_next_step"))
_GOOD, _GOOD_TH, _HAVE_GOOD = (OFF[f"estimator.good.{n}"] for n in ("values", "theta", "have"))
_LAST_DE, _LAST_THR, _REJ = OFF["estimator._last_dE"], OFF["estimator._last_thr"], OFF["estimator.health.input_rejects"]
_RESETS, _EVENT, _SKIPPED, _DISC = (OFF[f"estimator.health.{n}"] for n in (
    "covariance_resets", "reset_event", "skipped_steps", "step_discontinuities"))
_INIT, _MEAN = OFF["estimator.initialised"], OFF["k.ukf_reset_mean"]
_EG, _EA, _ETH, _EQ, _EH, _EV, _EHH, _EQH = (OFF[f"est.{n}"] for n in (
    "gamma_rad", "alpha_rad", "theta_rad", "q_radps", "h_ft", "V_fps", "h_hat_ft", "q_hat_radps"))
_BOUNDS_REQ = VALID_SMO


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
def _blend_steps(b):
    s = int(b[_BLEND_STEPS])
    return s if s > 1 else 1


@LAW.helper
def _covariance_reset(b):
    """UKFEstimator._covariance_reset -> _init_state(blend=blend_steps > 0): the initial mean (from the
    last good measurement) into xf, blended in; the mean is kept at k.ukf_reset_mean for filterpy."""
    b[_RESETS] += 1.0
    b[_EVENT] = 1.0
    if b[_HAVE_GOOD] != 0.0:
        V, h, q = b[_GOOD], b[_GOOD + 1], b[_GOOD + 2]
    else:
        V, h, q = b[_XF], b[_XF + 1], b[_XF + 4]
    alpha0 = b[_GOOD + 3] - 0.0 if b[_GOOD_TH] != 0.0 else b[_TRIM_A]
    m = _MEAN
    b[m], b[m + 1], b[m + 2], b[m + 3], b[m + 4] = V, h, 0.0, alpha0, q
    for i in range(5, N_X):
        b[m + i] = 0.0
    b[_RES] = b[_RES + 1] = b[_RES + 2] = b[_RES + 3] = 0.0        # CorrectionInterval.clear
    b[_NRES] = b[_NTH] = b[_NPROP] = 0.0
    b[_SUM_DE] = b[_SUM_B] = 0.0
    finite = True
    for i in range(N_X):
        if not math.isfinite(b[_XF + i]):
            finite = False
    if int(b[_BLEND_STEPS]) > 0 and finite:                        # OutputBlend.add
        steps = _blend_steps(b)
        for i in range(5):
            b[_OFF + i] += b[m + i] - b[_XF + i]
            b[_DEC + i] = b[_OFF + i] / steps
        b[_TICKS] = steps
    else:                                                          # OutputBlend.clear
        for i in range(5):
            b[_OFF + i] = 0.0
        b[_TICKS] = 0.0
    for i in range(N_X):
        b[_XF + i] = b[m + i]


@LAW.helper
def propagate(b, dE, throttle, dt):
    """UKFEstimator._propagate: one explicit-Euler step of the mean; True if it had to re-initialise."""
    reset = False
    if not b[_XF] > 1.0:
        _covariance_reset(b)
        reset = True
    om = b[_OM:_OM + 8]
    beta = b[_BETA]
    d = derivative(b, _XF, dE, thrust_lbf(om, b[_XF], beta), om, b[_INV_TAU:_INV_TAU + 5])
    for i in range(N_X):
        b[_D + i] = d[i]
        b[_XF + i] += dt * d[i]
    b[_BETA_D] += dt * (-b[_ENGINE] * b[_BETA_D] - b[_ENGINE + 1] * (b[_BETA] - throttle))   # NominalEngine.step
    b[_BETA] += dt * b[_BETA_D]
    b[_SUM_DE] += dE                                               # CorrectionInterval.add_step
    b[_SUM_B] += beta
    b[_NPROP] += 1.0
    b[_LAST_DE], b[_LAST_THR] = dE, throttle
    if b[_TICKS] > 0:                                              # OutputBlend.advance
        b[_TICKS] -= 1.0
        if b[_TICKS] == 0.0:
            for i in range(5):
                b[_OFF + i] = 0.0
        else:
            for i in range(5):
                b[_OFF + i] -= b[_DEC + i]
    return reset


@LAW.helper
def catch_up(b, step, dt):
    """UKFEstimator._catch_up: propagate over samples never seen, commands held; True if it reset."""
    if b[_NEXT] < 0.0:
        b[_NEXT] = step
        return False
    gap = step - int(b[_NEXT])
    if gap == 0:
        return False
    reset = False
    if 0 < gap <= int(b[_MAX_GAP]):
        for _ in range(gap):
            reset |= propagate(b, b[_LAST_DE], b[_LAST_THR], dt)
            b[_NEXT] += 1.0
        b[_SKIPPED] += gap
    else:
        b[_DISC] += 1.0
    return reset


@LAW.helper
def ukf_sync(b, n, dt):
    """UKFEstimator.sync: n missed cycles (the caller runs it only when initialised)."""
    if b[_NEXT] >= 0.0 and b[_INIT] != 0.0:
        return catch_up(b, int(b[_NEXT]) + n, dt)
    return False


@LAW.helper
def ukf_output(b, valid, V, h, g, a, q, th, e, thr, lag):
    """UKFEstimator.output: the blended mean; the gyro's q when the tuning says so and the sample is good."""
    x, o = _XF, _OFF
    b[_EV] = b[x] - b[o]
    b[_EH] = b[x + 1] - b[o + 1]
    b[_EG] = b[x + 2] - b[o + 2]
    b[_EA] = b[x + 3] - b[o + 3]
    b[_ETH] = b[_EG] + b[_EA]
    b[_EHH] = b[_EH]
    b[_EQH] = b[x + 4] - b[o + 4]
    if b[_MEAS_Q] != 0.0 and check_sample(b, valid, VALID_SMO, V, h, q, g, a, th, e, thr) < 0:
        b[_EQ] = q + lag * b[_DT] * b[_D + 4] if lag else q
    else:
        b[_EQ] = b[x + 4] - b[o + 4]


@LAW.helper
def ukf_advance(b, step, valid, V, h, g, a, q, th, e, thr, dE, throttle, dt, lag, fresh):
    """UKFEstimator.advance for an initialised filter: residuals of a fresh sample, then one step."""
    reset = False
    if not fresh:
        reset |= catch_up(b, step + lag, dt)
        reset |= propagate(b, dE, throttle, dt)
        b[_NEXT] = step + lag + 1
        return reset
    reason = check_sample(b, valid, VALID_SMO, V, h, q, g, a, th, e, thr)
    now = step + lag
    reset |= catch_up(b, now, dt)
    if reason >= 0:
        b[_REJ + reason] += 1.0
    else:
        b[_GOOD], b[_GOOD + 1], b[_GOOD + 2] = V, h, q                # _remember
        has_theta = (valid & VALID_THETA) != 0
        b[_GOOD_TH] = 1.0 if has_theta else 0.0
        b[_GOOD + 3] = th if has_theta else 0.0
        b[_HAVE_GOOD] = 1.0
        age = lag * dt                                               # CorrectionInterval.add_sample
        x = _XF
        if age:
            back_V, back_q = age * b[_D], age * b[_D + 4]
        else:
            back_V, back_q = 0.0, 0.0
        b[_RES] += V - (b[x] - back_V)
        b[_RES + 1] += h - (b[x + 1] - (b[_DH] + age) * b[x] * math.sin(b[x + 2]))
        b[_RES + 2] += q - (b[x + 4] - back_q + b[x + 9])
        b[_NRES] += 1.0
        if has_theta:
            b[_RES + 3] += th - (b[x + 2] + b[x + 3] + b[x + 8] - (b[_DTH] + age) * b[x + 4])
            b[_NTH] += 1.0
    reset |= propagate(b, dE, throttle, dt)
    b[_NEXT] = now + 1
    return reset
