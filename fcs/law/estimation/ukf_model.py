"""Process and measurement models of the UKF estimator: the nominal longitudinal model plus biases.

State x (10), paper units:
    V [ft/s], h [ft], gamma [rad], alpha [rad], q [rad/s],
    k_a [-]: relative error of the specific aerodynamic force scale rho S / m (Table 1: drho, dS and dm
       scale lift, drag and thrust alike, eqs (6)-(8), (18), (20), (22); +0.215 on the paper's corner),
    b_gamma [rad/s]: remaining lift / flight-path bias, b_q [rad/s^2]: pitching-moment bias (dI, dc,
    dce and dCMa, which changes the sign of C_M,alpha on the corner, ERRATA E4),
    b_theta [rad]: INS pitch bias (a sensor bias that averaging cannot remove and that maps one to one
    into alpha, carried to keep P_alpha honest), b_gyro [rad/s]: rate-gyro bias (it would integrate
    into alpha through alpha' = q - gamma').
    V'     = (1 + k_a) (T cos alpha - D^)/m0 - mu sin(gamma)/r^2                 eq (1), nominal constants
    h'     = V sin(gamma)                                                         eq (2)
    gamma' = (1 + k_a) (L^ + T sin alpha)/(m0 V) - (mu - V^2 r) cos(gamma)/(V r^2) + b_gamma   eq (3)
    alpha' = q - gamma'                                                           eq (4)
    q'     = M^_yy/I0 + b_q                                                       eq (5), (79)
    k_a', b' = -k_a / tau, -b / tau                                               first-order Gauss-Markov
The thrust T comes from the throttle command through a nominal engine model (eq (11)); it is an input,
not a state. Measurements: V, h, q + b_gyro and, when present, the INS pitch theta = gamma + alpha + b_theta,
h and theta with an optional delay compensated to first order. Observability: a thrust change makes k_a
visible in V' (T is known), which then calibrates the lift; in steady flight k_a (or b_gamma) and alpha
are not separable from V, h, q alone.
All functions work on plain floats (the 1 kHz mean propagation) or on lists (the sigma points).
"""
from __future__ import annotations

import math

from fcs.law.estimation import onboard_model as om

N_X = 10
IX_V, IX_H, IX_GAMMA, IX_ALPHA, IX_Q, IX_KA, IX_BG, IX_BQ, IX_BTH, IX_BGYRO = range(N_X)
STATE_NAMES = ("V_fps", "h_ft", "gamma_rad", "alpha_rad", "q_radps", "k_aero", "b_gamma_radps",
               "b_q_radps2", "b_theta_rad", "b_gyro_radps")
IZ_V, IZ_H, IZ_Q, IZ_THETA = range(4)


def derivative(x, dE_rad: float, T_lbf: float, inv_tau: tuple) -> tuple:
    """dx/dt of the 10-state model at x (sequence of 10 floats), elevator dE [rad], thrust T [lbf];
    inv_tau: 1/tau [1/s] of k_a, b_gamma, b_q, b_theta, b_gyro. With k_a = b = 0 this is
    onboard_model's v_dot_nominal, V sin(gamma), gamma_dot_nominal and q_dot_nominal."""
    V, h, g, a, q = x[0], x[1], x[2], x[3], x[4]
    scale = 1.0 + x[5]
    r = h + om.R_EARTH_FT
    qbar_S = om.HALF_RHO_S * V * V
    sg, cg = math.sin(g), math.cos(g)
    drag = om.drag_lbf(qbar_S, a)                                                   # (13)
    lift = om.lift_lbf(qbar_S, a)                                                   # (12)
    gdot = (scale * (lift + T_lbf * math.sin(a)) / (om.M0_SLUG * V)
            - (om.MU_FT3_S2 - V * V * r) * cg / (V * r * r) + x[6])
    return (scale * (T_lbf * math.cos(a) - drag) / om.M0_SLUG - om.MU_FT3_S2 * sg / (r * r),
            V * sg,
            gdot,
            q - gdot,
            om.q_dot_nominal(V, a, q, dE_rad) + x[7],
            -x[5] * inv_tau[0],
            -x[6] * inv_tau[1],
            -x[7] * inv_tau[2],
            -x[8] * inv_tau[3],
            -x[9] * inv_tau[4])


def propagate_heun(x: list, dE_rad: float, beta: float, T_s: float, substeps: int, inv_tau: tuple) -> list:
    """x after T_s [s] of the model with dE and engine throttle beta held (Heun, `substeps` steps).

    The coarse propagation of the sigma points between corrections; the thrust follows V.
    """
    h = T_s / substeps
    y = list(x)
    tmp = [0.0] * N_X
    for _ in range(substeps):
        k1 = derivative(y, dE_rad, om.thrust_lbf(y[0], beta), inv_tau)
        for i in range(N_X):
            tmp[i] = y[i] + h * k1[i]
        k2 = derivative(tmp, dE_rad, om.thrust_lbf(tmp[0], beta), inv_tau)
        for i in range(N_X):
            y[i] += 0.5 * h * (k1[i] + k2[i])
    return y


def measurement(x, with_theta: bool, delay_h_s: float, delay_theta_s: float) -> list:
    """Predicted [V, h, q (+ gyro bias) (, theta (+ INS bias))] of state x, the h and theta delays
    compensated to first order."""
    z = [x[IX_V], x[IX_H] - delay_h_s * x[IX_V] * math.sin(x[IX_GAMMA]), x[IX_Q] + x[IX_BGYRO]]
    if with_theta:
        z.append(x[IX_GAMMA] + x[IX_ALPHA] + x[IX_BTH] - delay_theta_s * x[IX_Q])
    return z


def process_noise_diag(T_s: float, proc_var, param_var, param_tau_s) -> list:
    """Diagonal of Q over T_s [s]: random walks (variance rate proc_var [unit^2/s]) for the kinematic
    states, exact discrete Gauss-Markov increments var (1 - exp(-2 T / tau)) for the parameters."""
    q = [v * T_s for v in proc_var]
    q += [var * (1.0 - math.exp(-2.0 * T_s / tau)) for var, tau in zip(param_var, param_tau_s)]
    return q


class NominalEngine:
    """Eq (11) with nominal damping and frequency: throttle command -> throttle beta (semi-implicit Euler)."""

    __slots__ = ("two_xi_wn", "wn2", "beta", "beta_dot")

    def __init__(self, xi: float, wn_radps: float, beta0: float) -> None:
        self.two_xi_wn = 2.0 * xi * wn_radps
        self.wn2 = wn_radps * wn_radps
        self.beta = beta0
        self.beta_dot = 0.0

    def step(self, beta_c: float, dt_s: float) -> None:
        self.beta_dot += dt_s * (-self.two_xi_wn * self.beta_dot - self.wn2 * (self.beta - beta_c))
        self.beta += dt_s * self.beta_dot
