"""Compiled small blocks of the cycle: command filters, PI, guidance (24), commands, input check, limiter.

Each is the transcription of its reference (named beside it), the same operations in the same order,
on the buffer of fcs.law.kernels.layout (`b`, offsets from OFF).
"""
from __future__ import annotations

import math

from fcs.law.kernels.kset import LAW
from fcs.law.kernels.layout import OFF

_PI_I, _PI_SAT, _PI_FROZEN = OFF["pi.integral"], OFF["pi.saturated"], OFF["pi.frozen"]
_KP, _KI, _LO, _HI = OFF["p.pi_kp"], OFF["p.pi_ki"], OFF["p.pi_lo"], OFF["p.pi_hi"]
_BOUNDS, _UNKNOWN = OFF["p.bounds"], OFF["p.unknown_valid"]
_H0, _V0, _N_ALT, _N_SPEED, _STEPS_AT = OFF["p.h0"], OFF["p.V0"], OFF["p.n_alt"], OFF["p.n_speed"], OFF["p.steps_at"]
_LIM_L, _LIM_R, _LIM_LAST = OFF["p.lim_L"], OFF["p.lim_R_step"], OFF["limiter.last"]
NON_FINITE, OUT_OF_RANGE, MISSING_CHANNEL, USABLE = 0, 1, 2, -1     # fcs.law.input_check
VALID_V, VALID_H, VALID_GAMMA, VALID_ALPHA, VALID_Q, VALID_THETA = 1, 2, 4, 8, 16, 32  # fcs.law.records


@LAW.helper
def filter_advance(b, x, phi, gam, u):
    """fcs.law.control.command_filter.ThirdOrderFilter.advance: state b[x:x+3], Phi b[phi:phi+9]."""
    y, yd, ydd = b[x], b[x + 1], b[x + 2]
    b[x] = b[phi] * y + b[phi + 1] * yd + b[phi + 2] * ydd + b[gam] * u
    b[x + 1] = b[phi + 3] * y + b[phi + 4] * yd + b[phi + 5] * ydd + b[gam + 1] * u
    b[x + 2] = b[phi + 6] * y + b[phi + 7] * yd + b[phi + 8] * ydd + b[gam + 2] * u


@LAW.helper
def pi_step(b, V_d, V, dt):
    """fcs.law.control.pi_speed.PISpeedController.output then .advance: throttle command; the integrator
    advances by dt."""
    e = V_d - V
    u = b[_PI_I] + b[_KP] * e
    pushing_out = False
    if u > b[_HI]:
        u = b[_HI]
        b[_PI_SAT] = 1.0
        pushing_out = e > 0
    elif u < b[_LO]:
        u = b[_LO]
        b[_PI_SAT] = 1.0
        pushing_out = e < 0
    else:
        b[_PI_SAT] = 0.0
    if not (pushing_out or b[_PI_FROZEN] != 0.0):
        b[_PI_I] += b[_KI] * e * dt
    return u


@LAW.helper
def flight_path(h, h_d, V, gamma, h_d_dot, h_d_ddot, k_hf, feedforward):
    """(gamma_d, gamma_d'): eq (24) (fcs.law.control.flight_path.flight_path_demand) or with the
    demand's rate fed forward (flight_path_demand_feedforward)."""
    if feedforward:
        arg = (h_d_dot - k_hf * (h - h_d)) / V
    else:
        arg = -k_hf * (h - h_d) / V
    if arg > 0.999:
        arg = 0.999
    elif arg < -0.999:
        arg = -0.999
    if feedforward:
        arg_dot = (h_d_ddot - k_hf * (V * math.sin(gamma) - h_d_dot)) / V
    else:
        arg_dot = -k_hf * (V * math.sin(gamma) - h_d_dot) / V
    return math.asin(arg), arg_dot / math.sqrt(1.0 - arg * arg)


@LAW.helper
def commands(b, t):
    """(h_cmd, V_cmd) at mission time t: fcs.law.control.commands.CommandSchedule (steps (t_i, size))."""
    at = int(b[_STEPS_AT])
    h = b[_H0]
    for i in range(int(b[_N_ALT])):
        if t >= b[at + 2 * i]:
            h += b[at + 2 * i + 1]
    at += 2 * int(b[_N_ALT])
    V = b[_V0]
    for i in range(int(b[_N_SPEED])):
        if t >= b[at + 2 * i]:
            V += b[at + 2 * i + 1]
    return h, V


@LAW.helper
def _channel(v, lo, hi):
    if not math.isfinite(v):
        return NON_FINITE
    return USABLE if lo <= v <= hi else OUT_OF_RANGE


@LAW.helper
def check_sample(b, valid, required, V, h, q, g, a, th, e, thr):
    """fcs.law.input_check.check_sample: USABLE (-1) or the reason of the first problem.
    Bounds b[p.bounds]: V, h, q, gamma, alpha, theta, elevator, throttle (lo, hi each)."""
    k = _BOUNDS
    if valid & int(b[_UNKNOWN]):
        return OUT_OF_RANGE
    if valid & required != required:
        return MISSING_CHANNEL
    if (b[k + 12] <= e <= b[k + 13] and b[k + 14] <= thr <= b[k + 15]
            and (not valid & VALID_V or b[k] <= V <= b[k + 1])
            and (not valid & VALID_H or b[k + 2] <= h <= b[k + 3])
            and (not valid & VALID_Q or b[k + 4] <= q <= b[k + 5])
            and (not valid & VALID_GAMMA or b[k + 6] <= g <= b[k + 7])
            and (not valid & VALID_ALPHA or b[k + 8] <= a <= b[k + 9])
            and (not valid & VALID_THETA or b[k + 10] <= th <= b[k + 11])):
        return USABLE
    r = _channel(e, b[k + 12], b[k + 13])
    if r < 0:
        r = _channel(thr, b[k + 14], b[k + 15])
    if r < 0 and valid & VALID_V:
        r = _channel(V, b[k], b[k + 1])
    if r < 0 and valid & VALID_H:
        r = _channel(h, b[k + 2], b[k + 3])
    if r < 0 and valid & VALID_Q:
        r = _channel(q, b[k + 4], b[k + 5])
    if r < 0 and valid & VALID_GAMMA:
        r = _channel(g, b[k + 6], b[k + 7])
    if r < 0 and valid & VALID_ALPHA:
        r = _channel(a, b[k + 8], b[k + 9])
    if r < 0 and valid & VALID_THETA:
        r = _channel(th, b[k + 10], b[k + 11])
    return r


@LAW.helper
def limiter_apply(b, u, n_elapsed):
    """fcs.law.control.limited_filter.ElevatorLimiter.output then .advance: within +-L, at most n R dt from
    the last."""
    step = b[_LIM_R] * n_elapsed
    last = b[_LIM_LAST]
    lo, hi = last - step, last + step
    u = hi if u > hi else (lo if u < lo else u)
    L = b[_LIM_L]
    u = L if u > L else (-L if u < -L else u)
    b[_LIM_LAST] = u
    return u


@LAW.helper
def limited_filter_advance(b, x, p, x_c0, dt):
    """fcs.law.control.limited_filter.LimitedFilter.advance: state b[x] (x, x'), parameters b[p]
    (M, R, k_pos, k_rate)."""
    M, R = b[p], b[p + 1]
    u = M if x_c0 > M else (-M if x_c0 < -M else x_c0)
    r = b[p + 2] * (u - b[x])
    r = R if r > R else (-R if r < -R else r)
    b[x + 1] += b[p + 3] * (r - b[x + 1])
    b[x] += dt * b[x + 1]


@LAW.helper
def limited_filter_reset(b, x, p, x0):
    """LimitedFilter.reset: at rest at x0 within the magnitude limit."""
    M = b[p]
    b[x] = M if x0 > M else (-M if x0 < -M else x0)
    b[x + 1] = 0.0
