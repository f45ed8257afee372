"""The one float64 buffer of a compiled flight computer: parameters, state and signals at fixed offsets.

A compiled control cycle is one numba call with this buffer as its only array (numba's dispatch costs
about 0.1 us per array argument), so everything lives in it:
  - parameters ("p." names): written once from the FcsConfig (fcs.law.kernels.params), read-only;
  - the state: every dynamic field of the reference objects (fcs.law.flight_computer.FlightComputer and
    its filters, PI, DSC, limiter and estimator), named by its attribute path in that object tree, so
    fcs.law.kernels.sync copies the two ways (checkpoints, the cross-channel state, the slow paths)
    by name; the kind says how: f float, i int, b bool, n int or None (-1), L a list of floats
    (copied in place), I a list of ints, T a tuple of floats;
  - the signals of the cycle (fcs.law.signals.SIGNAL_NAMES order): `FlightComputer.signal_array`;
  - "k." scratch the kernels hand to Python (a UKF reset's mean).
Entries of another estimator or law are there but unused (one layout for every configuration: one
compiled signature). Sizes that depend on the configuration (the RBF banks, the command steps) follow
the fixed part, at offsets the parameters hold (fcs.law.kernels.params).
Integers and flags are stored as floats (exact up to 2^53).
"""
from __future__ import annotations

from fcs.law.signals import SIGNAL_NAMES

# group: which configurations have the entry ("fc" all; "limiter" known actuator limits; "dsc" every DSC;
# "limit" the limit-aware DSC; "est" every estimator, "smo" the SMOs, "ukf" the UKF's (what its 50 Hz
# correction reads or writes), "ukf1k" the UKF's 1 kHz bookkeeping; "p" parameters; "k" scratch)
ENTRIES = (
    # -- parameters ------------------------------------------------------------------------------
    ("p.dt", 1, "p"), ("p.k_hf", 1, "p"), ("p.feedforward", 1, "p"), ("p.limit_aware", 1, "p"),
    ("p.has_limiter", 1, "p"), ("p.shaped", 1, "p"), ("p.startup_steps", 1, "p"), ("p.trim_elevator", 1, "p"),
    ("p.transfer_time", 1, "p"), ("p.estimator", 1, "p"), ("p.required_valid", 1, "p"),
    ("p.max_catch_up", 1, "p"),
    ("p.hf_phi", 9, "p"), ("p.hf_gam", 3, "p"), ("p.vf_phi", 9, "p"), ("p.vf_gam", 3, "p"),
    ("p.pi_kp", 1, "p"), ("p.pi_ki", 1, "p"), ("p.pi_lo", 1, "p"), ("p.pi_hi", 1, "p"),
    ("p.alpha1", 1, "p"), ("p.alpha2", 1, "p"), ("p.alpha3", 1, "p"), ("p.tau2", 1, "p"), ("p.tau3", 1, "p"),
    ("p.k2", 1, "p"), ("p.k3", 1, "p"), ("p.dsc_V_norm", 1, "p"), ("p.weight_trim", 1, "p"),
    ("p.f2", 4, "p"), ("p.f3", 4, "p"),            # M, R, k_pos, k_rate of a LimitedFilter
    ("p.g1n", 1, "p"), ("p.g3n", 1, "p"), ("p.m123", 3, "p"), ("p.compensate", 1, "p"),
    ("p.lim_L", 1, "p"), ("p.lim_R_step", 1, "p"),
    ("p.h0", 1, "p"), ("p.V0", 1, "p"), ("p.n_alt", 1, "p"), ("p.n_speed", 1, "p"), ("p.steps_at", 1, "p"),
    ("p.bounds", 16, "p"),                         # input check: V, h, q, gamma, alpha, theta, elevator, throttle
    ("p.unknown_valid", 1, "p"),
    ("p.smo", 11, "p"),     # eta1..4, k_h, k_q, k_gamma, k_alpha, phi_h, phi_q, V_norm
    ("p.smo_rate_q_hat", 1, "p"), ("p.gamma0", 1, "p"), ("p.alpha0", 1, "p"),
    ("p.om", 8, "p"),       # onboard model: mu, R_E, m0, I0, cbar0, ce0, C_T slope, rho0 S0 / 2
    ("p.ukf_measured_q", 1, "p"), ("p.ukf_period", 1, "p"), ("p.ukf_blend_steps", 1, "p"),
    ("p.ukf_inv_tau", 5, "p"), ("p.ukf_delay_h", 1, "p"), ("p.ukf_delay_theta", 1, "p"),
    ("p.ukf_engine", 2, "p"), ("p.ukf_trim_alpha", 1, "p"), ("p.ukf_max_catch_up", 1, "p"),
    ("p.dsc_bank", 1, "p"), ("p.smo_bank", 1, "p"),   # offsets of the banks' descriptors
    # -- the cycle -------------------------------------------------------------------------------
    ("_run_steps", 1, "i", "fc"), ("cycles", 1, "i", "fc"), ("stale_cycles", 1, "i", "fc"),
    ("late_samples", 1, "i", "fc"), ("input_rejects", 3, "I", "fc"), ("safe_mode", 1, "b", "fc"),
    ("_started", 1, "b", "fc"), ("_reseed_next", 1, "b", "fc"), ("_fade_w", 1, "f", "fc"),
    ("_last_tick", 1, "i", "fc"), ("_last_sample_step", 1, "i", "fc"), ("_last_rejected", 1, "b", "fc"),
    ("_fade_from", 2, "T", "fc"), ("_h_cmd_ft", 1, "f", "fc"), ("_V_cmd_fps", 1, "f", "fc"),
    ("cmd.elevator_rad", 1, "f", "fc"), ("cmd.throttle", 1, "f", "fc"),
    ("est.gamma_rad", 1, "f", "fc"), ("est.alpha_rad", 1, "f", "fc"), ("est.theta_rad", 1, "f", "fc"),
    ("est.q_radps", 1, "f", "fc"), ("est.h_ft", 1, "f", "fc"), ("est.V_fps", 1, "f", "fc"),
    ("est.h_hat_ft", 1, "f", "fc"), ("est.q_hat_radps", 1, "f", "fc"),
    ("h_filter.y", 1, "f", "fc"), ("h_filter.y_dot", 1, "f", "fc"), ("h_filter.y_ddot", 1, "f", "fc"),
    ("V_filter.y", 1, "f", "fc"), ("V_filter.y_dot", 1, "f", "fc"), ("V_filter.y_ddot", 1, "f", "fc"),
    ("pi.integral", 1, "f", "fc"), ("pi.saturated", 1, "b", "fc"), ("pi.frozen", 1, "b", "fc"),
    ("limiter.last", 1, "f", "limiter"),
    # -- the DSC (30)-(50) and the limit-aware DSC ---------------------------------------------------
    ("dsc.frozen", 1, "b", "dsc"), ("dsc.started", 1, "b", "dsc"), ("dsc.weights_loaded", 1, "b", "dsc"),
    ("dsc.z2", 1, "f", "dsc"), ("dsc.z3", 1, "f", "dsc"), ("dsc.S1", 1, "f", "dsc"), ("dsc.S2", 1, "f", "dsc"),
    ("dsc.S3", 1, "f", "dsc"), ("dsc.xbar2", 1, "f", "dsc"), ("dsc.xbar3", 1, "f", "dsc"),
    ("dsc.z2_dot", 1, "f", "dsc"), ("dsc.z3_dot", 1, "f", "dsc"),
    ("dsc._reanchor", 1, "b", "dsc"), ("dsc._lag2", 1, "f", "dsc"), ("dsc._lag3", 1, "f", "dsc"),
    ("dsc.f2.x", 1, "f", "limit"), ("dsc.f2.x_dot", 1, "f", "limit"), ("dsc.f3.x", 1, "f", "limit"),
    ("dsc.f3.x_dot", 1, "f", "limit"), ("dsc.xi1", 1, "f", "limit"), ("dsc.xi2", 1, "f", "limit"),
    ("dsc.xi3", 1, "f", "limit"), ("dsc.u0", 1, "f", "limit"), ("dsc._y_r_dot", 1, "f", "limit"),
    ("dsc._drive", 3, "L", "limit"),
    # -- estimators -------------------------------------------------------------------------------
    ("estimator.frozen", 1, "b", "est"),          # every estimator (an SMO's is its observer's)
    ("estimator.obs.h_hat", 1, "f", "smo"), ("estimator.obs.q_hat", 1, "f", "smo"),
    ("estimator.obs.gamma_hat", 1, "f", "smo"), ("estimator.obs.alpha_hat", 1, "f", "smo"),
    ("estimator.obs.h_err", 1, "f", "smo"), ("estimator.obs.q_err", 1, "f", "smo"),
    ("estimator.obs.q_dot", 1, "f", "smo"),
    ("estimator._V", 1, "f", "smo"), ("estimator._dE", 1, "f", "smo"), ("estimator._beta", 1, "f", "smo"),
    ("estimator._h_m", 1, "f", "smo"), ("estimator._q_m", 1, "f", "smo"), ("estimator._q_dot_m", 1, "f", "smo"),
    ("estimator._age_s", 1, "f", "smo"), ("estimator._dt_hint", 1, "f", "smo"),
    ("estimator.initialised", 1, "b", "ukf1k"),
    ("estimator.xf", 10, "L", "ukf"), ("estimator._blend.off", 5, "L", "ukf"),
    ("estimator._blend._dec", 5, "L", "ukf"), ("estimator._blend.ticks", 1, "i", "ukf"),
    ("estimator._iv.res", 4, "L", "ukf"), ("estimator._iv.n_res", 1, "i", "ukf"),
    ("estimator._iv.n_theta", 1, "i", "ukf"), ("estimator._iv.n_prop", 1, "i", "ukf"),
    ("estimator._iv.sum_dE", 1, "f", "ukf"), ("estimator._iv.sum_beta", 1, "f", "ukf"),
    ("estimator.engine.beta", 1, "f", "ukf1k"), ("estimator.engine.beta_dot", 1, "f", "ukf1k"),
    ("estimator._d", 10, "T", "ukf1k"), ("estimator._next_step", 1, "n", "ukf1k"),
    ("estimator.good.values", 4, "L", "ukf"), ("estimator.good.theta", 1, "b", "ukf"),
    ("estimator.good.have", 1, "b", "ukf"), ("estimator._last_dE", 1, "f", "ukf1k"),
    ("estimator._last_thr", 1, "f", "ukf1k"), ("estimator.health.input_rejects", 3, "I", "ukf1k"),
    ("estimator.health.covariance_resets", 1, "i", "ukf"), ("estimator.health.reset_event", 1, "b", "ukf"),
    ("estimator.health.skipped_steps", 1, "i", "ukf1k"), ("estimator.health.step_discontinuities", 1, "i", "ukf1k"),
    ("k.ukf_reset_mean", 10, "k"),
    # -- the cycle's signals (FcsSignals, read by name or as one array) -------------------------------
    *((f"signals.{n}", 1, "i" if n in ("sample_step", "cycles_elapsed") else "f", "fc") for n in SIGNAL_NAMES),
)


def _offsets() -> tuple[dict, int]:
    off, at = {}, 0
    for e in ENTRIES:
        if e[0] in off:
            raise ValueError(f"layout: {e[0]} twice")
        off[e[0]] = at
        at += e[1]
    return off, at


OFF, N_FIXED = _offsets()
SIGNALS = OFF["signals." + SIGNAL_NAMES[0]]   # the signal block, SIGNAL_NAMES order
N_SIGNALS = len(SIGNAL_NAMES)

# estimator kinds (p.estimator)
EST_TRUTH, EST_SMO_MODEL, EST_SMO_NN, EST_UKF = range(4)
ESTIMATOR_KIND = {"truth": EST_TRUTH, "smo-model": EST_SMO_MODEL, "smo-nn": EST_SMO_NN, "ukf": EST_UKF}

# return codes of the cycle kernel
RC_OK = 0            # the command and the signals are this cycle's
RC_HOLD = 1          # the sample was rejected (now or before): the last command holds
RC_SLOW = 2          # a cycle the compiled path does not run (start, re-seed): run the reference, nothing changed
RC_UKF_RESET = 3     # as RC_OK, and the UKF re-initialised its mean: Python resets filterpy's x and P

# A bank descriptor (at p.dsc_bank / p.smo_bank): its sizes, the state offsets of its arrays, then per
# network: dims, centres per dim, first input column, first row, 1/(2 sigma^2), 1/(sqrt(2 pi) sigma),
# dt * gain, 1 - dt * gain * leakage, offset of the grid's axis values, the axis spacing D and
# exp(-2 D^2 / (2 sigma^2)) (fcs.law.kernels.rbf's recurrence).
BANK_HEAD = 8        # n_nets, n_rows, n_inputs, x, xi, theta, out, s (offsets)
BANK_NET = 11
