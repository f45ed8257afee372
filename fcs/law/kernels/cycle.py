"""The compiled control cycle: fcs.law.flight_computer.FlightComputer.step as one numba call.

`cycle(b, tick, step, V, h, gamma, alpha, q, theta, elevator_applied, throttle_applied, valid)` runs one
cycle on the buffer of fcs.law.kernels.layout with the sample's fields as scalars (cheaper to pass than
to store into an array from Python) and returns a code (layout.RC_*): the command and the signals are
then in the buffer. Order and arithmetic are the reference's (its docstring): input check, catch-up
over missed cycles, the estimate, guidance (24) or its feedforward form, the DSC (paper or
limit-aware), the PI, the start-up fade, the bumpless transfer, the limiter, the estimator's advance,
the command filters, the signals. The cycles the reference alone runs (the first usable sample, which
starts the estimator; the first after a warm restart, which re-seeds it; a UKF not yet initialised)
return RC_SLOW before anything is changed, and the caller runs the reference on the same state.
"""
from __future__ import annotations

from numba import float64, int64

from fcs.law.kernels import dsc, smo, ukf_mean
from fcs.law.kernels.blocks import check_sample, commands, filter_advance, flight_path, limiter_apply, pi_step
from fcs.law.kernels.kset import LAW
from fcs.law.kernels.layout import (EST_SMO_MODEL, EST_SMO_NN, EST_TRUTH, EST_UKF, OFF, RC_HOLD, RC_OK, RC_SLOW,
                                    RC_UKF_RESET, SIGNALS)
from fcs.law.signals import SIGNAL_INDEX

_DT, _KHF, _FF, _LA, _HAS_LIM = OFF["p.dt"], OFF["p.k_hf"], OFF["p.feedforward"], OFF["p.limit_aware"], OFF["p.has_limiter"]
_SHAPED, _STARTUP, _TRIM_E, _TRANSFER = OFF["p.shaped"], OFF["p.startup_steps"], OFF["p.trim_elevator"], OFF["p.transfer_time"]
_KIND, _REQ, _MAX = OFF["p.estimator"], OFF["p.required_valid"], OFF["p.max_catch_up"]
_HF, _VF = OFF["h_filter.y"], OFF["V_filter.y"]
_HF_PHI, _HF_GAM, _VF_PHI, _VF_GAM = OFF["p.hf_phi"], OFF["p.hf_gam"], OFF["p.vf_phi"], OFF["p.vf_gam"]
_RUN, _CYCLES, _STALE, _LATE, _REJ = OFF["_run_steps"], OFF["cycles"], OFF["stale_cycles"], OFF["late_samples"], OFF["input_rejects"]
_STARTED, _RESEED, _FADE_W, _LAST_TICK = OFF["_started"], OFF["_reseed_next"], OFF["_fade_w"], OFF["_last_tick"]
_LAST_STEP, _LAST_REJ, _FADE_FROM = OFF["_last_sample_step"], OFF["_last_rejected"], OFF["_fade_from"]
_HCMD, _VCMD, _CMD_E, _CMD_T = OFF["_h_cmd_ft"], OFF["_V_cmd_fps"], OFF["cmd.elevator_rad"], OFF["cmd.throttle"]
_UKF_INIT = OFF["estimator.initialised"]
_EG, _EA, _ETH, _EQ, _EH, _EV, _EHH, _EQH = (OFF[f"est.{n}"] for n in (
    "gamma_rad", "alpha_rad", "theta_rad", "q_radps", "h_ft", "V_fps", "h_hat_ft", "q_hat_radps"))
_S1, _S2, _S3, _Z2, _Z3 = OFF["dsc.S1"], OFF["dsc.S2"], OFF["dsc.S3"], OFF["dsc.z2"], OFF["dsc.z3"]
_SIG = {name: SIGNALS + i for name, i in SIGNAL_INDEX.items()}
_G_T, _G_HCMD, _G_VCMD, _G_HD, _G_VD = (_SIG[n] for n in ("t_s", "h_cmd_ft", "V_cmd_fps", "h_d_ft", "V_d_fps"))
_G_GD, _G_GDD = _SIG["gamma_d_rad"], _SIG["gamma_d_dot_radps"]
_G_EST = _SIG["gamma_est_rad"]        # gamma, alpha, theta, q, h, V estimates, h^, q^, S1..S3, z2, z3
_G_E, _G_T2, _G_EAPP, _G_STEP, _G_N = (_SIG[n] for n in ("elevator_rad", "throttle", "elevator_applied_rad",
                                                         "sample_step", "cycles_elapsed"))


def _check_signal_order() -> None:
    names = ("gamma_est_rad", "alpha_est_rad", "theta_est_rad", "q_est_radps", "h_est_ft", "V_est_fps",
             "h_hat_ft", "q_hat_radps", "S1", "S2", "S3", "z2", "z3")
    if tuple(SIGNAL_INDEX[n] for n in names) != tuple(range(SIGNAL_INDEX[names[0]], SIGNAL_INDEX[names[0]] + 13)):
        raise ImportError("fcs.law.kernels.cycle writes the estimate and DSC signals as one block: keep their order")


_check_signal_order()


@LAW.helper
def _elapsed(b, step, tick, fresh):
    """FlightComputer._elapsed: (cycles since the last one, cycles the sample is older than this one)."""
    last = int(b[_LAST_TICK])
    mx = int(b[_MAX])
    n_elapsed = tick - last if 0 <= last < tick else 1
    if n_elapsed > mx:
        n_elapsed = 1
    b[_LAST_TICK] = tick
    lag = tick - step
    if lag or not fresh:
        if lag < 0 or lag > mx:
            lag = 0
        if not fresh:
            b[_STALE] += 1.0
        elif lag:
            b[_LATE] += 1.0
    return n_elapsed, lag


@LAW.helper
def _shape(b, dE, beta_c, n_elapsed):
    """FlightComputer._shape: start-up fade, bumpless transfer, limiter, the law told what was sent."""
    adapt = True
    startup = b[_STARTUP]
    if b[_RUN] < startup:
        b[_RUN] += n_elapsed
        w = min(1.0, b[_RUN] / startup)
        dE = b[_TRIM_E] + w * (dE - b[_TRIM_E])
        adapt = False
    if b[_FADE_W] < 1.0:
        w = min(1.0, b[_FADE_W] + b[_DT] * n_elapsed / b[_TRANSFER])
        b[_FADE_W] = w
        e0, t0 = b[_FADE_FROM], b[_FADE_FROM + 1]
        dE = e0 + w * (dE - e0)
        beta_c = t0 + w * (beta_c - t0)
    if b[_HAS_LIM] != 0.0:
        dE = limiter_apply(b, dE, n_elapsed)
    if b[_LA] != 0.0:
        dsc.limit_aware_commit(b, dE, adapt)
    return dE, beta_c


@LAW.kernel(int64(float64[::1], int64, int64, float64, float64, float64, float64, float64, float64, float64,
                  float64, int64))
def cycle(b, tick, step, V, h, g, a, q, th, e_app, t_app, valid):
    """One control cycle at mission time tick * dt with the newest sample (see the module docstring)."""
    kind = int(b[_KIND])
    if b[_STARTED] == 0.0 or b[_RESEED] != 0.0 or (kind == EST_UKF and b[_UKF_INIT] == 0.0):
        return RC_SLOW
    fresh = step != int(b[_LAST_STEP])
    if fresh:                                                               # FlightComputer._accept
        b[_LAST_STEP] = step
        reason = check_sample(b, valid, int(b[_REQ]), V, h, q, g, a, th, e_app, t_app)
        b[_LAST_REJ] = 1.0 if reason >= 0 else 0.0
        if reason >= 0:
            b[_REJ + reason] += 1.0
            return RC_HOLD
    elif b[_LAST_REJ] != 0.0:
        return RC_HOLD
    b[_CYCLES] += 1.0
    dt = b[_DT]
    n_elapsed, lag = _elapsed(b, step, tick, fresh)
    t = tick * dt
    reset = False
    if n_elapsed > 1:
        for _ in range(n_elapsed - 1):                  # the missed steps, with the raw commands held
            filter_advance(b, _HF, _HF_PHI, _HF_GAM, b[_HCMD])
            filter_advance(b, _VF, _VF_PHI, _VF_GAM, b[_VCMD])
        if kind == EST_SMO_MODEL or kind == EST_SMO_NN:
            smo.smo_sync(b, n_elapsed - 1, dt)
        elif kind == EST_UKF:
            reset |= ukf_mean.ukf_sync(b, n_elapsed - 1, dt)
    if kind == EST_TRUTH:                                                   # estimator.output
        b[_EG], b[_EA], b[_ETH] = g, a, a + g
        b[_EQ] = b[_EQH] = q
        b[_EH] = b[_EHH] = h
        b[_EV] = V
    elif kind == EST_UKF:
        ukf_mean.ukf_output(b, valid, V, h, g, a, q, th, e_app, t_app, lag)
    else:
        smo.smo_output(b, V, h, q, lag)
    hf_y, Vf_y = b[_HF], b[_VF]
    gd, gd_dot = flight_path(b[_EH], hf_y, b[_EV], b[_EG], b[_HF + 1], b[_HF + 2], b[_KHF], b[_FF] != 0.0)
    if b[_LA] != 0.0:
        dE = dsc.limit_aware_step(b, b[_EG], b[_ETH], b[_EQ], b[_EV], gd, gd_dot, n_elapsed)
    else:
        dE = dsc.paper_step(b, b[_EG], b[_ETH], b[_EQ], b[_EV], gd, gd_dot, n_elapsed)
    beta_c = pi_step(b, Vf_y, b[_EV], dt * n_elapsed)
    if b[_SHAPED] != 0.0 or b[_FADE_W] < 1.0:
        dE, beta_c = _shape(b, dE, beta_c, n_elapsed)
    if kind == EST_UKF:                                                     # estimator.advance
        reset |= ukf_mean.ukf_advance(b, step, valid, V, h, g, a, q, th, e_app, t_app, dE, beta_c, dt, lag, fresh)
    elif kind != EST_TRUTH:
        smo.smo_advance(b, V, h, q, dE, beta_c, dt, lag, fresh)
    h_cmd, V_cmd = commands(b, t)
    b[_HCMD], b[_VCMD] = h_cmd, V_cmd
    filter_advance(b, _HF, _HF_PHI, _HF_GAM, h_cmd)
    filter_advance(b, _VF, _VF_PHI, _VF_GAM, V_cmd)
    b[_CMD_E], b[_CMD_T] = dE, beta_c
    b[_G_T], b[_G_HCMD], b[_G_VCMD], b[_G_HD], b[_G_VD] = t, h_cmd, V_cmd, hf_y, Vf_y    # FlightComputer._publish
    b[_G_GD], b[_G_GDD] = gd, gd_dot
    est = _EG
    for i in range(8):
        b[_G_EST + i] = b[est + i]
    b[_G_EST + 8], b[_G_EST + 9], b[_G_EST + 10] = b[_S1], b[_S2], b[_S3]
    b[_G_EST + 11], b[_G_EST + 12] = b[_Z2], b[_Z3]
    b[_G_E], b[_G_T2], b[_G_EAPP] = dE, beta_c, e_app
    b[_G_STEP], b[_G_N] = step, n_elapsed
    return RC_UKF_RESET if reset else RC_OK
