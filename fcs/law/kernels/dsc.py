"""Compiled DSC (30)-(50) and the limit-aware DSC: transcriptions of fcs.law.control.dsc.DSCController and
fcs.law.control.dsc_limited.LimitAwareDSC (output, advance, sync over missed cycles), the same
operations in the same order, on the buffer of fcs.law.kernels.layout. The four networks are one bank
(fcs.law.kernels.rbf) with the inputs gf1 (gamma, theta, V), g1 (V), gf3 (gamma, theta, q, V), g3 (V),
V normalised by V_norm.
"""
from __future__ import annotations

from fcs.law.kernels import rbf
from fcs.law.kernels.blocks import limited_filter_reset
from fcs.law.kernels.kset import LAW
from fcs.law.kernels.layout import OFF

_BANK, _DT = OFF["p.dsc_bank"], OFF["p.dt"]
_A1, _A2, _A3, _TAU2, _TAU3 = OFF["p.alpha1"], OFF["p.alpha2"], OFF["p.alpha3"], OFF["p.tau2"], OFF["p.tau3"]
_K2, _K3, _VN, _WTRIM, _TRIM_E = OFF["p.k2"], OFF["p.k3"], OFF["p.dsc_V_norm"], OFF["p.weight_trim"], OFF["p.trim_elevator"]
_F2P, _F3P, _G1N, _G3N, _M = OFF["p.f2"], OFF["p.f3"], OFF["p.g1n"], OFF["p.g3n"], OFF["p.m123"]
_COMP = OFF["p.compensate"]
_FROZEN, _STARTED, _LOADED = OFF["dsc.frozen"], OFF["dsc.started"], OFF["dsc.weights_loaded"]
_Z2, _Z3, _S1, _S2, _S3 = OFF["dsc.z2"], OFF["dsc.z3"], OFF["dsc.S1"], OFF["dsc.S2"], OFF["dsc.S3"]
_XB2, _XB3, _Z2D, _Z3D = OFF["dsc.xbar2"], OFF["dsc.xbar3"], OFF["dsc.z2_dot"], OFF["dsc.z3_dot"]
_F2, _F3, _XI1, _XI2, _XI3 = OFF["dsc.f2.x"], OFF["dsc.f3.x"], OFF["dsc.xi1"], OFF["dsc.xi2"], OFF["dsc.xi3"]
_U0, _YRD, _DRIVE = OFF["dsc.u0"], OFF["dsc._y_r_dot"], OFF["dsc._drive"]
_REANCHOR, _LAG2, _LAG3 = OFF["dsc._reanchor"], OFF["dsc._lag2"], OFF["dsc._lag3"]


@LAW.helper
def _front(b, d, gamma, theta, q, V, y_r, y_r_dot):
    """What both laws' step begin with (DSCController._front): the bank's inputs (DSCController._set_inputs), its basis, the
    warm start of the weights on the first step (ERRATA E10), its outputs, S1 (30) and x_bar2 (35);
    returns (gf3, g3, S1, xbar2, started)."""
    vn = V / b[_VN]
    rbf.set_inputs(b, d, (gamma, theta, vn, vn, gamma, theta, q, vn, vn))
    rbf.basis(b, d)
    if b[_STARTED] == 0.0 and b[_WTRIM] != 0.0 and b[_LOADED] == 0.0:
        rbf.set_min_norm_output(b, d, 0, -theta)
        rbf.set_min_norm_output(b, d, 2, -b[_TRIM_E])
    rbf.outputs(b, d)
    out = int(b[d + 6])
    gf1, g1, gf3, g3 = b[out], b[out + 1], b[out + 2], b[out + 3]
    S1 = gamma - y_r                                                        # (30)
    xbar2 = -gf1 + g1 * y_r_dot - b[_A1] * S1                               # (35)
    return gf3, g3, S1, xbar2, b[_STARTED] != 0.0


@LAW.helper
def paper_step(b, gamma, theta, q, V, y_r, y_r_dot, n_elapsed):
    """DSCController.output then .advance: the elevator (48); filters (38), (42) and the weights advance by dt."""
    d = int(b[_BANK])
    if n_elapsed > 1:
        paper_catch_up(b, d, n_elapsed - 1)
    gf3, g3, S1, xbar2, started = _front(b, d, gamma, theta, q, V, y_r, y_r_dot)
    if not started:
        b[_Z2] = xbar2                                                      # (38) z2(0)
    elif b[_REANCHOR] != 0.0:
        b[_Z2] = xbar2 - b[_LAG2]                                           # (38) after a gap: no kick
    z2_dot = (xbar2 - b[_Z2]) / b[_TAU2]                                    # (53)
    S2 = theta - b[_Z2]                                                     # (39)
    xbar3 = -b[_A2] * S2 + z2_dot                                           # (41)
    if not started:
        b[_Z3] = xbar3                                                      # (42) z3(0)
        b[_STARTED] = 1.0
    elif b[_REANCHOR] != 0.0:
        b[_Z3] = xbar3 - b[_LAG3]                                           # (42) after a gap
        b[_REANCHOR] = 0.0
    z3_dot = (xbar3 - b[_Z3]) / b[_TAU3]
    S3 = q - b[_Z3]                                                         # (43)
    dE = -gf3 + g3 * z3_dot - b[_A3] * S3                                   # (48)
    if b[_FROZEN] == 0.0:
        s = int(b[d + 7])
        b[s] = S1                                                           # (36)
        b[s + 1] = -S1 * y_r_dot                                            # (37)
        b[s + 2] = S3                                                       # (49)
        b[s + 3] = -S3 * z3_dot                                             # (50)
        rbf.adapt(b, d)
    b[_Z2] += b[_K2] * (xbar2 - b[_Z2])                                     # (38)
    b[_Z3] += b[_K3] * (xbar3 - b[_Z3])                                     # (42)
    b[_S1], b[_S2], b[_S3] = S1, S2, S3
    b[_XB2], b[_XB3] = xbar2, xbar3
    b[_Z2D], b[_Z3D] = z2_dot, z3_dot
    return dE


@LAW.helper
def paper_catch_up(b, d, n_missed):
    """DSCController.sync: each filter along the ramp it tracks (its lag kept: no kick), weights by Euler."""
    if n_missed <= 0 or b[_STARTED] == 0.0:
        return
    n = float(n_missed)
    b[_Z2] += n * b[_K2] * b[_TAU2] * b[_Z2D]                               # (38), (53)
    b[_Z3] += n * b[_K3] * b[_TAU3] * b[_Z3D]                               # (42)
    if b[_FROZEN] == 0.0:
        for _ in range(n_missed):
            rbf.adapt(b, d)


@LAW.helper
def _integrate_xi(b):
    """LimitAwareDSC._integrate_xi: one Euler step of the compensating signals."""
    dt = b[_DT]
    xi1, xi2, xi3 = b[_XI1], b[_XI2], b[_XI3]
    b[_XI3] = xi3 + dt * (b[_M + 2] * xi3 + b[_G3N] * b[_DRIVE])
    b[_XI2] = xi2 + dt * (b[_M + 1] * xi2 + b[_DRIVE + 1] + xi3)
    b[_XI1] = xi1 + dt * (b[_M] * xi1 + b[_G1N] * (b[_DRIVE + 2] + xi2))


@LAW.helper
def limit_aware_catch_up(b, d, n_missed):
    """LimitAwareDSC.sync: compensation and weights over the missed cycles with their drives held,
    each filter along its input's ramp at its own rate (x += span x': its lag and rate kept)."""
    if n_missed <= 0 or b[_STARTED] == 0.0:
        return
    for _ in range(n_missed):
        _integrate_xi(b)
        if b[_FROZEN] == 0.0:
            rbf.adapt(b, d)
    span = n_missed * b[_DT]
    b[_F2] += span * b[_F2 + 1]
    b[_F3] += span * b[_F3 + 1]


@LAW.helper
def limit_aware_step(b, gamma, theta, q, V, y_r, y_r_dot, n_elapsed):
    """LimitAwareDSC.output: the law's elevator u0 [rad] ((48) with the filtered virtual controls)."""
    d = int(b[_BANK])
    if n_elapsed > 1:
        limit_aware_catch_up(b, d, n_elapsed - 1)
    gf3, g3, S1, xbar2, started = _front(b, d, gamma, theta, q, V, y_r, y_r_dot)
    if not started:
        limited_filter_reset(b, _F2, _F2P, xbar2)
    elif b[_REANCHOR] != 0.0:
        b[_F2] = xbar2 - b[_LAG2]                                           # after a gap: its lag, its rate
    z2, z2_dot = b[_F2], b[_F2 + 1]                                         # F2 replaces (38), (53)
    S2 = theta - z2                                                         # (39)
    xbar3 = -b[_A2] * S2 + z2_dot                                           # (41)
    if not started:
        limited_filter_reset(b, _F3, _F3P, xbar3)
        b[_STARTED] = 1.0
    elif b[_REANCHOR] != 0.0:
        M = b[_F3P]
        x = xbar3 - b[_LAG3]
        b[_F3] = M if x > M else (-M if x < -M else x)
        b[_REANCHOR] = 0.0
    z3, z3_dot = b[_F3], b[_F3 + 1]                                         # F3 replaces (42)
    S3 = q - z3                                                             # (43)
    u0 = -gf3 + g3 * z3_dot - b[_A3] * S3                                   # (48)
    b[_S1], b[_S2], b[_S3] = S1, S2, S3
    b[_XB2], b[_XB3] = xbar2, xbar3
    b[_Z2], b[_Z3] = z2, z3
    b[_Z2D], b[_Z3D] = z2_dot, z3_dot
    b[_U0] = u0
    b[_YRD] = y_r_dot
    return u0


@LAW.helper
def limit_aware_commit(b, dE, adapt):
    """LimitAwareDSC.advance: the elevator dE actually commanded; compensation, update laws, filters."""
    d = int(b[_BANK])
    xbar2, xbar3 = b[_XB2], b[_XB3]
    d0, d1, d2 = dE - b[_U0], b[_Z3] - xbar3, b[_Z2] - xbar2
    b[_DRIVE], b[_DRIVE + 1], b[_DRIVE + 2] = d0, d1, d2
    xi1, xi2, xi3 = b[_XI1], b[_XI2], b[_XI3]
    s = int(b[d + 7])
    if adapt and b[_FROZEN] == 0.0:
        if b[_COMP] != 0.0:
            v1, v3 = b[_S1] - xi1, b[_S3] - xi3
        else:
            v1, v3 = b[_S1], b[_S3]
        b[s] = v1                                                           # (36) with v1
        b[s + 1] = -v1 * b[_YRD]                                            # (37)
        b[s + 2] = v3                                                       # (49) with v3
        b[s + 3] = -v3 * b[_Z3D]                                            # (50)
        rbf.adapt(b, d)
    else:
        b[s] = b[s + 1] = b[s + 2] = b[s + 3] = 0.0
    dt = b[_DT]
    b[_XI3] = xi3 + dt * (b[_M + 2] * xi3 + b[_G3N] * d0)                 # compensation
    b[_XI2] = xi2 + dt * (b[_M + 1] * xi2 + d1 + xi3)
    b[_XI1] = xi1 + dt * (b[_M] * xi1 + b[_G1N] * (d2 + xi2))
    R, kp, kr = b[_F2P + 1], b[_F2P + 2], b[_F2P + 3]                       # F2, one step (no magnitude limit)
    r = kp * (xbar2 - b[_F2])
    r = R if r > R else (-R if r < -R else r)
    b[_F2 + 1] += kr * (r - b[_F2 + 1])
    b[_F2] += dt * b[_F2 + 1]
    M, R, kp, kr = b[_F3P], b[_F3P + 1], b[_F3P + 2], b[_F3P + 3]           # F3, one step
    u = M if xbar3 > M else (-M if xbar3 < -M else xbar3)
    r = kp * (u - b[_F3])
    r = R if r > R else (-R if r < -R else r)
    b[_F3 + 1] += kr * (r - b[_F3 + 1])
    b[_F3] += dt * b[_F3 + 1]
