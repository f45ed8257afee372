"""Winged-cone longitudinal dynamics, eqs (1)-(23) of the paper, paper units (ft, slug, lbf, rad, s).

State x (7): V [ft/s], h [ft], gamma [rad], alpha [rad], q [rad/s], beta [-], beta_dot [1/s].
Input u (2): beta_c [throttle command, fraction], deltaE [elevator, rad].

`dynamics(t, x, u, params)` is the checking public function (python-control style: a pure function of
(t, x, u, params)); `rhs(...)` is the fast scalar path the integrator calls, on plain floats with the
parameter-dependent constants folded once into a `Coeffs` tuple.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim_bridge.plant.params import MU_FT3_S2, R_EARTH_FT, PlantParams

N_STATE = 7
IX_V, IX_H, IX_GAMMA, IX_ALPHA, IX_Q, IX_BETA, IX_BETADOT = range(N_STATE)
STATE_NAMES = ("V_fps", "h_ft", "gamma_rad", "alpha_rad", "q_radps", "beta", "beta_dot")
N_INPUT = 2
IU_BETA_C, IU_ELEVATOR = range(N_INPUT)


class Coeffs(NamedTuple):
    """Parameter-dependent constants of eqs (6)-(23), folded once per run."""

    half_rho_S: float        # rho S / 2 [slug/ft]
    cbar_ft: float
    inv_m: float             # 1/m [1/slug]
    inv_I: float             # 1/I_yy [1/(slug ft^2)]
    ce: float                # eq (23)
    cma_lin: float           # 0.036617 (1 + dCMa), eq (15)
    ct_slope: float          # eq (14), beta < 1
    two_xi_wn: float         # eq (11)
    wn2: float
    limit_actuators: bool
    elevator_limit_rad: float
    throttle_min: float
    throttle_max: float


def coeffs(p: PlantParams) -> Coeffs:
    return Coeffs(
        half_rho_S=0.5 * p.rho_slugft3 * p.S_ft2,
        cbar_ft=p.cbar_ft,
        inv_m=1.0 / p.m_slug,
        inv_I=1.0 / p.Iyy_slugft2,
        ce=p.ce,
        cma_lin=0.036617 * (1.0 + p.dCMa),
        ct_slope=p.ct_slope,
        two_xi_wn=2.0 * p.engine_xi * p.engine_wn_radps,
        wn2=p.engine_wn_radps ** 2,
        limit_actuators=p.limit_actuators,
        elevator_limit_rad=p.elevator_limit_rad,
        throttle_min=p.throttle_min,
        throttle_max=p.throttle_max,
    )


def thrust_coefficient(beta: float, ct_slope: float) -> float:
    """C_T, eq (14) with the ERRATA E1 slope; continuous at beta = 1 for ct_slope = 0.02576."""
    return ct_slope * beta if beta < 1.0 else 0.0224 + 0.00336 * beta


def forces(V: float, gamma: float, alpha: float, q: float, beta: float, dE: float, c: Coeffs):
    """Lift, drag, thrust [lbf] and pitching moment [lbf ft], eqs (6)-(9), (12)-(17)."""
    qbar_S = c.half_rho_S * V * V
    a2 = alpha * alpha
    CL = 0.6203 * alpha                                                  # (12)
    CD = 0.6450 * a2 + 0.0043378 * alpha + 0.003772                      # (13)
    CT = thrust_coefficient(beta, c.ct_slope)                            # (14)
    CMa = -0.035 * a2 + c.cma_lin * alpha + 5.3261e-6                    # (15)
    CMq = (c.cbar_ft / (2.0 * V)) * q * (-6.796 * a2 + 0.3015 * alpha - 0.2289)  # (16)
    CMd = c.ce * (dE - alpha)                                            # (17)
    return qbar_S * CL, qbar_S * CD, qbar_S * CT, qbar_S * c.cbar_ft * (CMa + CMq + CMd)  # (6)-(9)


def rhs(V: float, h: float, gamma: float, alpha: float, q: float, beta: float, beta_dot: float,
        beta_c: float, dE: float, c: Coeffs) -> tuple:
    """Time derivative of the state, eqs (1)-(5) and (11), as a tuple of floats (fast path)."""
    if c.limit_actuators:
        dE = min(max(dE, -c.elevator_limit_rad), c.elevator_limit_rad)
        beta_c = min(max(beta_c, c.throttle_min), c.throttle_max)
    L, D, T, M = forces(V, gamma, alpha, q, beta, dE, c)
    r = h + R_EARTH_FT                                                   # (10)
    sg = math.sin(gamma)
    cg = math.cos(gamma)
    Vdot = (T * math.cos(alpha) - D) * c.inv_m - MU_FT3_S2 * sg / (r * r)  # (1)
    hdot = V * sg                                                        # (2)
    gdot = (L + T * math.sin(alpha)) * c.inv_m / V - (MU_FT3_S2 - V * V * r) * cg / (V * r * r)  # (3)
    adot = q - gdot                                                      # (4)
    qdot = M * c.inv_I                                                   # (5)
    bdd = -c.two_xi_wn * beta_dot - c.wn2 * beta + c.wn2 * beta_c        # (11)
    return (Vdot, hdot, gdot, adot, qdot, beta_dot, bdd)


def dynamics(t: float, x, u, params: PlantParams) -> np.ndarray:
    """Checked public dynamics: dx/dt at (t, x, u) for `params`. t is unused (autonomous)."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    if x.shape != (N_STATE,):
        raise ValueError(f"state must have shape ({N_STATE},) {STATE_NAMES}, got {x.shape}")
    if u.shape != (N_INPUT,):
        raise ValueError(f"input must have shape ({N_INPUT},) (beta_c, deltaE_rad), got {u.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
        raise ValueError("state and input must be finite")
    if x[IX_V] <= 0.0:
        raise ValueError(f"V must be positive, got {x[IX_V]} ft/s")
    return np.array(rhs(*x.tolist(), *u.tolist(), coeffs(params)))
