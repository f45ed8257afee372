"""Compiled sliding mode observers (78)-(81) and (96)-(99) with their estimator wrapper, the onboard model.

Transcriptions of fcs.law.estimation.smo (the observer's `advance`, both forms' model terms and the NN
form's update laws) and fcs.law.estimation.estimator.SMOEstimator (output, advance, the prediction on
missed or stale cycles), and of fcs.law.estimation.onboard_model: the same operations in the same
order, on the buffer of fcs.law.kernels.layout. The NN form's two networks are one bank
(fcs.law.kernels.rbf): qc (gamma^, theta^, q, dE, V), gammac (gamma^, theta^, V).
"""
from __future__ import annotations

import math

from fcs.law.kernels import rbf
from fcs.law.kernels.kset import LAW
from fcs.law.kernels.layout import EST_SMO_NN, OFF

_OM, _SMO, _RATE_Q_HAT, _KIND, _BANK = OFF["p.om"], OFF["p.smo"], OFF["p.smo_rate_q_hat"], OFF["p.estimator"], OFF["p.smo_bank"]
_HH, _QH, _GH, _AH = (OFF[f"estimator.obs.{n}"] for n in ("h_hat", "q_hat", "gamma_hat", "alpha_hat"))
_HE, _QE, _QD, _FROZEN = OFF["estimator.obs.h_err"], OFF["estimator.obs.q_err"], OFF["estimator.obs.q_dot"], OFF["estimator.frozen"]
_V, _DE, _BETA = OFF["estimator._V"], OFF["estimator._dE"], OFF["estimator._beta"]
_HM, _QM, _QDM, _AGE, _DTH = (OFF[f"estimator.{n}"] for n in ("_h_m", "_q_m", "_q_dot_m", "_age_s", "_dt_hint"))
_EG, _EA, _ETH, _EQ, _EH, _EV, _EHH, _EQH = (OFF[f"est.{n}"] for n in (
    "gamma_rad", "alpha_rad", "theta_rad", "q_radps", "h_ft", "V_fps", "h_hat_ft", "q_hat_radps"))
# p.om: mu, R_E, m0, I0, cbar0, ce0, C_T slope, rho0 S0 / 2


@LAW.helper
def thrust_lbf(om, V, beta):
    """onboard_model.thrust_lbf: T = qbar S C_T(beta), eqs (8), (14)."""
    ct = om[6] * beta if beta < 1.0 else 0.0224 + 0.00336 * beta
    return om[7] * V * V * ct


@LAW.helper
def gamma_dot_nominal(om, V, h, gamma, alpha, T):
    """onboard_model.gamma_dot_nominal, eq (80) without injection."""
    r = h + om[1]
    L = om[7] * V * V * 0.6203 * alpha
    return ((L + T * math.sin(alpha)) / (om[2] * V)
            - (om[0] - V * V * r) * math.cos(gamma) / (V * r * r))


@LAW.helper
def q_dot_nominal(om, V, alpha, q, dE):
    """onboard_model.q_dot_nominal: M^_yy / I_0 of eq (79), the measured q in the damping term."""
    a2 = alpha * alpha
    cm = ((-0.035 * a2 + 0.036617 * alpha + 5.3261e-6)
          + (om[4] / (2.0 * V)) * q * (-6.796 * a2 + 0.3015 * alpha - 0.2289)
          + om[5] * (dE - alpha))
    return om[7] * V * V * om[4] * cm / om[3]


@LAW.helper
def _sat(x):
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


@LAW.helper
def observer_advance(b, V, h, q, dE, beta_c, dt, adapt):
    """smo._SMOBase.advance with the model terms of ModelSMO or NNSMO (and NNSMO._adapt)."""
    c = _SMO   # eta1..4, k_h, k_q, k_gamma, k_alpha, phi_h, phi_q, V_norm
    h_err = h - b[_HH]
    q_err = q - b[_QH]
    sh = _sat(h_err / b[c + 8])
    sq = _sat(q_err / b[c + 9])
    nn = int(b[_KIND]) == EST_SMO_NN
    if nn:
        d = int(b[_BANK])
        vn = V / b[c + 10]
        g, th = b[_GH], b[_GH] + b[_AH]
        rbf.set_inputs(b, d, (g, th, q, dE, vn, g, th, vn))   # qc (5), gammac (3)
        rbf.basis(b, d)
        rbf.outputs(b, d)
        out = int(b[d + 6])
        g_model, q_model = b[out + 1], b[out]
    else:
        om = b[_OM:_OM + 8]
        T = thrust_lbf(om, V, beta_c)
        g_model = gamma_dot_nominal(om, V, h, b[_GH], b[_AH], T)
        q_model = q_dot_nominal(om, V, b[_AH], q, dE)
    h_dot = V * math.sin(b[_GH]) + b[c] * h_err + b[c + 4] * sh                 # (78) / (96)
    q_dot = q_model + b[c + 1] * q_err + b[c + 5] * sq                            # (79) / (97)
    g_dot = g_model + b[c + 2] * h_err + b[c + 6] * sh                            # (80) / (98)
    rate = b[_QH] if b[_RATE_Q_HAT] != 0.0 else q
    a_dot = rate - g_dot + b[c + 3] * q_err + b[c + 7] * sq                       # (81) / (99)
    if adapt and b[_FROZEN] == 0.0 and nn:
        d = int(b[_BANK])
        s = int(b[d + 7])
        b[s] = q_err                        # theta_qc' after (111)
        b[s + 1] = b[c + 4] / V * sh        # theta_gammac' after (121)
        rbf.adapt(b, d)
    b[_HH] += dt * h_dot
    b[_QH] += dt * q_dot
    b[_GH] += dt * g_dot
    b[_AH] += dt * a_dot
    b[_HE], b[_QE] = h_err, q_err
    b[_QD] = q_dot


@LAW.helper
def _predict(b, dt):
    """SMOEstimator._predict: a step without a new sample, the last measurement carried forward."""
    b[_AGE] += dt
    age = b[_AGE]
    V = b[_V]
    observer_advance(b, V, b[_HM] + age * V * math.sin(b[_GH]), b[_QM] + age * b[_QDM], b[_DE], b[_BETA], dt,
                     False)


@LAW.helper
def smo_sync(b, n, dt):
    """SMOEstimator.sync: n missed cycles, commands held."""
    for _ in range(n):
        _predict(b, dt)


@LAW.helper
def smo_output(b, V, h, q, lag):
    """SMOEstimator.output: the estimate of this cycle (an old measurement carried to the cycle's time)."""
    b[_EG] = b[_GH]
    b[_EA] = b[_AH]
    b[_ETH] = b[_GH] + b[_AH]
    if lag:
        age = lag * b[_DTH]
        b[_EQ] = q + age * b[_QDM]
        b[_EH] = h + age * V * math.sin(b[_GH])
    else:
        b[_EQ] = q
        b[_EH] = h
    b[_EV] = V
    b[_EHH] = b[_HH]
    b[_EQH] = b[_QH]


@LAW.helper
def smo_advance(b, V, h, q, dE, beta, dt, lag, fresh):
    """SMOEstimator.advance: inject a fresh measurement (one `lag` cycles old extrapolated first)."""
    b[_DE], b[_BETA] = dE, beta
    b[_DTH] = dt
    if not fresh:
        _predict(b, dt)
        return
    b[_V] = V
    if lag:
        age = lag * dt
        observer_advance(b, V, h + age * V * math.sin(b[_GH]), q + age * b[_QD], dE, beta, dt, True)
    else:
        observer_advance(b, V, h, q, dE, beta, dt, True)
    b[_HM], b[_QM], b[_QDM], b[_AGE] = h, q, b[_QD], lag * dt
