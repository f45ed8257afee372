"""The flight computer's own nominal model of the vehicle (section VI): nominal constants only.

This is the "onboard aero database" of the observers: L^, M^_yy and T of eqs (78)-(81) with the
nominal m_0, I_0, S_0, c_0, rho_0 and c_e = 0.0292. It is written independently of the plant
simulator (fcs never imports sim_bridge); a test checks the two agree on the nominal plant.
"""
from __future__ import annotations

import math

MU_FT3_S2 = 1.39e16
R_EARTH_FT = 20_903_500.0
M0_SLUG = 9375.0
I0_SLUGFT2 = 7.0e6
S0_FT2 = 3603.0
CBAR0_FT = 80.0
RHO0_SLUGFT3 = 0.24325e-4
CE0 = 0.0292
CT_SLOPE = 0.02576  # ERRATA E1
HALF_RHO_S = 0.5 * RHO0_SLUGFT3 * S0_FT2


def lift_lbf(qbar_S_lbf: float, alpha: float) -> float:
    """L = qbar S C_L, eqs (7), (12); qbar_S_lbf = rho V^2 S / 2 [lbf]."""
    return qbar_S_lbf * 0.6203 * alpha


def drag_lbf(qbar_S_lbf: float, alpha: float) -> float:
    """D = qbar S C_D, eqs (6), (13)."""
    return qbar_S_lbf * (0.6450 * alpha * alpha + 0.0043378 * alpha + 0.003772)


def thrust_lbf(V_fps: float, beta: float) -> float:
    """T = qbar S C_T(beta), eqs (8), (14)."""
    ct = CT_SLOPE * beta if beta < 1.0 else 0.0224 + 0.00336 * beta
    return HALF_RHO_S * V_fps * V_fps * ct


def gamma_dot_nominal(V_fps: float, h_ft: float, gamma: float, alpha: float, T_lbf: float) -> float:
    """(L^ + T sin alpha)/(m V) - (mu - V^2 r) cos(gamma)/(V r^2), eq (80) without injection."""
    r = h_ft + R_EARTH_FT
    L = lift_lbf(HALF_RHO_S * V_fps * V_fps, alpha)
    return ((L + T_lbf * math.sin(alpha)) / (M0_SLUG * V_fps)
            - (MU_FT3_S2 - V_fps * V_fps * r) * math.cos(gamma) / (V_fps * r * r))


def q_dot_nominal(V_fps: float, alpha: float, q: float, dE: float) -> float:
    """M^_yy / I_0 of eq (79), with the measured q in the damping term."""
    a2 = alpha * alpha
    cm = ((-0.035 * a2 + 0.036617 * alpha + 5.3261e-6)
          + (CBAR0_FT / (2.0 * V_fps)) * q * (-6.796 * a2 + 0.3015 * alpha - 0.2289)
          + CE0 * (dE - alpha))
    return HALF_RHO_S * V_fps * V_fps * CBAR0_FT * cm / I0_SLUGFT2


def v_dot_nominal(V_fps: float, h_ft: float, gamma: float, alpha: float, T_lbf: float) -> float:
    """(T cos alpha - D)/m - mu sin(gamma)/r^2, eq (1) with nominal constants."""
    r = h_ft + R_EARTH_FT
    D = drag_lbf(HALF_RHO_S * V_fps * V_fps, alpha)
    return (T_lbf * math.cos(alpha) - D) / M0_SLUG - MU_FT3_S2 * math.sin(gamma) / (r * r)
