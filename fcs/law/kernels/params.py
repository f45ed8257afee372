"""The buffer of a compiled flight computer, built from its reference twin (fcs.law.kernels.layout).

`build_buffer(ref)` takes every parameter from the reference FlightComputer of the same configuration
(its filters' Phi and Gamma, its PI's limits, its DSC's and estimator's derived constants), so the two
compute with the same numbers; the state is then copied from it (fcs.law.kernels.sync). After the
fixed part come the configuration's variable parts: the command steps, and each RBF bank's descriptor
(layout.BANK_HEAD, BANK_NET per network), its axis values and scratch, and its arrays x, xi, theta,
out, s (the same order as fcs.law.control.rbf_bank.RBFBank's, so they copy to and from it).
"""
from __future__ import annotations

import math

import numpy as np

from fcs.law.estimation import onboard_model as om
from fcs.law.flight_computer import MAX_CATCH_UP
from fcs.law.input_check import BOUNDS, _UNKNOWN_VALID
from fcs.law.kernels.layout import BANK_HEAD, BANK_NET, ESTIMATOR_KIND, N_FIXED, OFF

BOUND_ORDER = ("V_fps", "h_ft", "q_radps", "gamma_rad", "alpha_rad", "theta_rad", "elevator_rad", "throttle")


def _bank_size(bank) -> int:
    nets = bank.nets
    return (BANK_HEAD + BANK_NET * len(nets) + sum(2 * n.cfg.centres_per_dim for n in nets)
            + len(bank.x) + 2 * len(bank.xi) + 2 * len(nets))


def _put_bank(buf: np.ndarray, at: int, bank) -> dict:
    """The descriptor, axis values and arrays of reference bank `bank` at `at`; {array: offset}."""
    nets = bank.nets
    n_rows, n_in = len(bank.xi), len(bank.x)
    at_axes = at + BANK_HEAD + BANK_NET * len(nets)
    at_x = at_axes + sum(2 * n.cfg.centres_per_dim for n in nets)
    arrays = {"x": at_x, "xi": at_x + n_in, "theta": at_x + n_in + n_rows, "out": at_x + n_in + 2 * n_rows,
              "s": at_x + n_in + 2 * n_rows + len(nets)}
    buf[at:at + BANK_HEAD] = (len(nets), n_rows, n_in, arrays["x"], arrays["xi"], arrays["theta"], arrays["out"],
                              arrays["s"])
    row = col = 0
    axis_at = at_axes
    for k, net in enumerate(nets):
        c = net.cfg
        m = c.centres_per_dim
        axis = np.linspace(c.lo, c.hi, m) if m > 1 else np.array([(c.lo + c.hi) / 2])   # rbf.grid_centres
        buf[axis_at:axis_at + m] = axis
        inv2s2 = 1.0 / (2.0 * c.sigma ** 2)
        spacing = float(axis[1] - axis[0]) if m > 1 else 0.0
        buf[at + BANK_HEAD + BANK_NET * k:at + BANK_HEAD + BANK_NET * (k + 1)] = (
            c.dims, m, col, row, inv2s2, 1.0 / (math.sqrt(2.0 * math.pi) * c.sigma),
            bank._dt_gain[row], bank._decay[row], axis_at, spacing, math.exp(-2.0 * spacing * spacing * inv2s2))
        row += net.size
        col += c.dims
        axis_at += 2 * m
    return arrays


def build_buffer(ref) -> tuple[np.ndarray, dict]:
    """(the buffer, {bank name: {array: offset}}) of reference flight computer `ref`, parameters set."""
    cfg, sched, est = ref.cfg, ref.schedule, ref.estimator
    kind = ESTIMATOR_KIND[est.name]
    smo_bank = est.obs.bank if est.name == "smo-nn" else None
    steps = list(sched.altitude_steps) + list(sched.speed_steps)
    size = N_FIXED + 2 * len(steps) + _bank_size(ref.dsc.bank) + (_bank_size(smo_bank) if smo_bank is not None else 0)
    b = np.zeros(size)

    def put(name, value) -> None:
        v = np.ravel(np.asarray(value, dtype=float))
        b[OFF[name]:OFF[name] + v.size] = v

    put("p.dt", cfg.dt_s)
    put("p.k_hf", cfg.guidance.k_hf_per_s)
    put("p.feedforward", ref._feedforward)
    put("p.limit_aware", ref._limit_aware)
    put("p.has_limiter", ref.limiter is not None)
    put("p.shaped", ref._shaped)
    put("p.startup_steps", ref._startup_steps)
    put("p.trim_elevator", cfg.trim.elevator_rad)
    put("p.transfer_time", cfg.transfer_time_s)
    put("p.estimator", kind)
    put("p.required_valid", est.required_valid)
    put("p.max_catch_up", MAX_CATCH_UP)
    put("p.hf_phi", ref.h_filter._phi)
    put("p.hf_gam", ref.h_filter._gam)
    put("p.vf_phi", ref.V_filter._phi)
    put("p.vf_gam", ref.V_filter._gam)
    put("p.pi_kp", cfg.pi.kp_per_fps)
    put("p.pi_ki", cfg.pi.ki_per_fps_s)
    put("p.pi_lo", ref.pi.lo)
    put("p.pi_hi", ref.pi.hi)
    d = cfg.dsc
    for k in ("alpha1", "alpha2", "alpha3"):
        put(f"p.{k}", getattr(d, k))
    put("p.tau2", d.tau2_s)
    put("p.tau3", d.tau3_s)
    put("p.k2", ref.dsc._k2)
    put("p.k3", ref.dsc._k3)
    put("p.dsc_V_norm", d.V_norm_fps)
    put("p.weight_trim", d.weight_init == "trim")
    if ref._limit_aware:
        c = ref.dsc
        put("p.f2", (c.f2.M, c.f2.R, c.f2.k_pos, c.f2.k_rate))
        put("p.f3", (c.f3.M, c.f3.R, c.f3.k_pos, c.f3.k_rate))
        put("p.g1n", c.g1n)
        put("p.g3n", c.g3n)
        put("p.m123", (c._m1, c._m2, c._m3))
        put("p.compensate", c._compensate)
    if ref.limiter is not None:
        put("p.lim_L", ref.limiter.L)
        put("p.lim_R_step", ref.limiter.R_step)
    put("p.h0", sched.h0_ft)
    put("p.V0", sched.V0_fps)
    put("p.n_alt", len(sched.altitude_steps))
    put("p.n_speed", len(sched.speed_steps))
    at = N_FIXED
    put("p.steps_at", at)
    for t_i, size_i in steps:
        b[at], b[at + 1] = t_i, size_i
        at += 2
    put("p.bounds", [v for name in BOUND_ORDER for v in BOUNDS[name]])
    put("p.unknown_valid", _UNKNOWN_VALID)
    s = cfg.smo
    put("p.smo", (s.eta1_ob, s.eta2_ob, s.eta3_ob, s.eta4_ob, s.k_h, s.k_q, s.k_gamma, s.k_alpha, s.phi_h_ft,
                  s.phi_q_radps, s.V_norm_fps))
    put("p.smo_rate_q_hat", s.alpha_rate_source == "q_hat")
    put("p.gamma0", 0.0)
    put("p.alpha0", cfg.trim.alpha_rad)
    put("p.om", (om.MU_FT3_S2, om.R_EARTH_FT, om.M0_SLUG, om.I0_SLUGFT2, om.CBAR0_FT, om.CE0, om.CT_SLOPE,
                 om.HALF_RHO_S))
    if est.name == "ukf":
        put("p.ukf_measured_q", est._use_measured_q)
        put("p.ukf_period", est.period_steps)
        put("p.ukf_blend_steps", est.blend_steps)
        put("p.ukf_inv_tau", est.noise.inv_tau)
        put("p.ukf_delay_h", est.noise.delay_h)
        put("p.ukf_delay_theta", est.noise.delay_theta)
        put("p.ukf_engine", (est.engine.two_xi_wn, est.engine.wn2))
        put("p.ukf_trim_alpha", cfg.trim.alpha_rad)
        from fcs.law.estimation.ukf import MAX_CATCH_UP_STEPS
        put("p.ukf_max_catch_up", MAX_CATCH_UP_STEPS)
    banks = {}
    put("p.dsc_bank", at)
    banks["dsc.bank"] = _put_bank(b, at, ref.dsc.bank)
    at += _bank_size(ref.dsc.bank)
    if smo_bank is not None:
        put("p.smo_bank", at)
        banks["estimator.obs.bank"] = _put_bank(b, at, smo_bank)
    return b, banks
