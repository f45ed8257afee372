"""Compiled plant step: RK4 of eqs (1)-(23) with the elevator servo's states, the actuator limits, the envelope.

`step(b, beta_c, dE_c, dt)` is sim_bridge.plant.integrator.PlantIntegrator.step on the buffer below (the
same operations in the same order as model.rhs, forces, integrator.rk4_step / rk4_step_servo and
actuators.servo_rhs: the reference's bits), followed by PlantSim.diverged's envelope test; it returns
1 if the new state is outside the envelope (or not finite), else 0.

Buffer (float64, B_* offsets): the run's coefficients (model.Coeffs, mu, R_E, the servo's actuators.Coeffs,
the integrator's flags and throttle limits, the envelope), then the state x (7), the servo (2) and the
sample block (8).
"""
from __future__ import annotations

import math

from numba import float64, int64

from sim_bridge.plant.kernels.kset import PLANT

# model.Coeffs in its order, then mu, R_E, the servo (L, R, k_pos, k_rate), the integrator's flags
B_COEFFS, N_COEFFS = 0, 13
B_MU, B_RE = 13, 14
B_SERVO = 15
B_IDEAL, B_HAS_SERVO, B_SUBSTEPS, B_THR_LO, B_THR_HI = 19, 20, 21, 22, 23
B_H0, B_V0, B_LIMITS = 24, 25, 26       # limits: alpha, gamma, |h - h0|, |V - V0|, q (plant_sim.DIVERGENCE_LIMITS)
B_X, B_SV = 31, 38
B_OUT = 40              # the sample's values (sim_bridge.plant.kernels.sensor.sample): 6 channels, dE, throttle applied
N_BUFFER = 48


@PLANT.helper
def rhs(b, V, h, gamma, alpha, q, beta, beta_dot, beta_c, dE):
    """model.rhs with model.forces: dx/dt, eqs (1)-(5), (11), as a tuple."""
    if b[9] != 0.0:                                                      # c.limit_actuators
        dE = min(max(dE, -b[10]), b[10])
        beta_c = min(max(beta_c, b[11]), b[12])
    half_rho_S, cbar, inv_m, inv_I, ce, cma_lin, ct_slope = b[0], b[1], b[2], b[3], b[4], b[5], b[6]
    qbar_S = half_rho_S * V * V
    a2 = alpha * alpha
    CL = 0.6203 * alpha                                                  # (12)
    CD = 0.6450 * a2 + 0.0043378 * alpha + 0.003772                      # (13)
    CT = ct_slope * beta if beta < 1.0 else 0.0224 + 0.00336 * beta      # (14)
    CMa = -0.035 * a2 + cma_lin * alpha + 5.3261e-6                      # (15)
    CMq = (cbar / (2.0 * V)) * q * (-6.796 * a2 + 0.3015 * alpha - 0.2289)  # (16)
    CMd = ce * (dE - alpha)                                              # (17)
    L, D, T, M = qbar_S * CL, qbar_S * CD, qbar_S * CT, qbar_S * cbar * (CMa + CMq + CMd)  # (6)-(9)
    mu = b[B_MU]
    r = h + b[B_RE]                                                      # (10)
    sg = math.sin(gamma)
    cg = math.cos(gamma)
    Vdot = (T * math.cos(alpha) - D) * inv_m - mu * sg / (r * r)         # (1)
    hdot = V * sg                                                        # (2)
    gdot = (L + T * math.sin(alpha)) * inv_m / V - (mu - V * V * r) * cg / (V * r * r)  # (3)
    adot = q - gdot                                                      # (4)
    qdot = M * inv_I                                                     # (5)
    bdd = -b[7] * beta_dot - b[8] * beta + b[8] * beta_c                 # (11)
    return (Vdot, hdot, gdot, adot, qdot, beta_dot, bdd)


@PLANT.helper
def rk4_step(b, beta_c, dE, dt):
    """integrator.rk4_step: x advanced by dt in place, inputs held."""
    x = B_X
    V, h, g, a, q, be, bd = b[x], b[x + 1], b[x + 2], b[x + 3], b[x + 4], b[x + 5], b[x + 6]
    hs = 0.5 * dt
    k1 = rhs(b, V, h, g, a, q, be, bd, beta_c, dE)
    k2 = rhs(b, V + hs * k1[0], h + hs * k1[1], g + hs * k1[2], a + hs * k1[3], q + hs * k1[4],
             be + hs * k1[5], bd + hs * k1[6], beta_c, dE)
    k3 = rhs(b, V + hs * k2[0], h + hs * k2[1], g + hs * k2[2], a + hs * k2[3], q + hs * k2[4],
             be + hs * k2[5], bd + hs * k2[6], beta_c, dE)
    k4 = rhs(b, V + dt * k3[0], h + dt * k3[1], g + dt * k3[2], a + dt * k3[3], q + dt * k3[4],
             be + dt * k3[5], bd + dt * k3[6], beta_c, dE)
    w = dt / 6.0
    for i in range(7):
        b[x + i] += w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@PLANT.helper
def servo_rhs(b, dE, dE_dot, u_c):
    """actuators.servo_rhs: (dE', dE_dot') for the held command u_c."""
    L, R = b[B_SERVO], b[B_SERVO + 1]
    u = u_c if u_c <= L else L
    if u < -L:
        u = -L
    r = b[B_SERVO + 2] * (u - dE)
    if r > R:
        r = R
    elif r < -R:
        r = -R
    return dE_dot, b[B_SERVO + 3] * (r - dE_dot)


@PLANT.helper
def rk4_step_servo(b, beta_c, dE_c, dt):
    """integrator.rk4_step_servo: airframe and servo advanced by dt in place, command dE_c held."""
    x = B_X
    V, h, g, a, q, be, bd = b[x], b[x + 1], b[x + 2], b[x + 3], b[x + 4], b[x + 5], b[x + 6]
    e, ed = b[B_SV], b[B_SV + 1]
    hs = 0.5 * dt
    k1 = rhs(b, V, h, g, a, q, be, bd, beta_c, e)
    s1 = servo_rhs(b, e, ed, dE_c)
    e2 = e + hs * s1[0]
    k2 = rhs(b, V + hs * k1[0], h + hs * k1[1], g + hs * k1[2], a + hs * k1[3], q + hs * k1[4],
             be + hs * k1[5], bd + hs * k1[6], beta_c, e2)
    s2 = servo_rhs(b, e2, ed + hs * s1[1], dE_c)
    e3 = e + hs * s2[0]
    k3 = rhs(b, V + hs * k2[0], h + hs * k2[1], g + hs * k2[2], a + hs * k2[3], q + hs * k2[4],
             be + hs * k2[5], bd + hs * k2[6], beta_c, e3)
    s3 = servo_rhs(b, e3, ed + hs * s2[1], dE_c)
    e4 = e + dt * s3[0]
    k4 = rhs(b, V + dt * k3[0], h + dt * k3[1], g + dt * k3[2], a + dt * k3[3], q + dt * k3[4],
             be + dt * k3[5], bd + dt * k3[6], beta_c, e4)
    s4 = servo_rhs(b, e4, ed + dt * s3[1], dE_c)
    w = dt / 6.0
    for i in range(7):
        b[x + i] += w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    b[B_SV] = e + w * (s1[0] + 2.0 * s2[0] + 2.0 * s3[0] + s4[0])
    b[B_SV + 1] = ed + w * (s1[1] + 2.0 * s2[1] + 2.0 * s3[1] + s4[1])


@PLANT.helper
def outside_envelope(b):
    """PlantSim.diverged's test: 1 if the state is not finite or outside the envelope, else 0."""
    x = B_X
    total = 0.0
    for i in range(7):
        total += b[x + i]
    lim = B_LIMITS
    if (math.isfinite(total) and abs(b[x + 3]) <= b[lim] and abs(b[x + 2]) <= b[lim + 1]
            and abs(b[x + 1] - b[B_H0]) <= b[lim + 2] and abs(b[x] - b[B_V0]) <= b[lim + 3]
            and abs(b[x + 4]) <= b[lim + 4]):
        return 0
    return 1


@PLANT.kernel(int64(float64[::1], float64, float64, float64))
def step(b, beta_c, dE, dt):
    """PlantIntegrator.step (ZOH over dt, `substeps` RK4 steps), then the envelope test (1: outside)."""
    n = int(b[B_SUBSTEPS])
    if b[B_IDEAL] == 0.0:                                                # _step_actuated
        beta_c = min(max(beta_c, b[B_THR_LO]), b[B_THR_HI])
        h = dt / n
        if b[B_HAS_SERVO] == 0.0:
            L = b[B_SERVO]
            dE = min(max(dE, -L), L)
            for _ in range(n):
                rk4_step(b, beta_c, dE, h)
        else:
            for _ in range(n):
                rk4_step_servo(b, beta_c, dE, h)
    elif n == 1:
        rk4_step(b, beta_c, dE, dt)
    else:
        h = dt / n
        for _ in range(n):
            rk4_step(b, beta_c, dE, h)
    return outside_envelope(b)
