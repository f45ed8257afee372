"""Every gain of sections VI and VII in one frozen configuration, overridable from TOML.

`FcsConfig()` is the paper's design (plus the ERRATA resolutions, each marked). `load_config(d)`
takes a nested dict (e.g. parsed TOML) of overrides; unknown keys, wrong types, and values outside
their documented range are refused with a `ConfigError` naming the dotted key, before anything runs.
Every number overridden must be finite and within +-MAX_OVERRIDE (1e6; the largest of the paper's
values is 15,160 ft/s): a gain of 1e308 would overflow the first cycle.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field


MAX_OVERRIDE = 1.0e6


class ConfigError(ValueError):
    """A configuration value that cannot be used; the message names the dotted key."""


@dataclass(frozen=True)
class CommandFilterConfig:
    """Third-order command filter k/(s+a)^3 (section VII.a): altitude 0.125/(s+0.5)^3, speed 1/(s+1)^3."""

    gain: float
    pole_radps: float


@dataclass(frozen=True)
class GuidanceConfig:
    """Flight-path demand of eq (24): gamma_d = asin(-k_hf (h - h_d) / V)."""

    k_hf_per_s: float = 0.15


@dataclass(frozen=True)
class PIConfig:
    """PI airspeed controller (section VII.a, ERRATA E6): speed error in ft/s, throttle as a fraction."""

    kp_per_fps: float = 0.6
    ki_per_fps_s: float = 0.8
    throttle_min: float = 0.0          # anti-windup: command clamped here and integration stopped
    throttle_max: float = 2.0


@dataclass(frozen=True)
class RBFConfig:
    """Gaussian RBF network of eq (27): centres on an even grid over [lo, hi]^dims, width sigma.

    gain is the diagonal of Gamma, leakage is the sigma-modification eta of the update law.
    """

    dims: int
    centres_per_dim: int
    lo: float
    hi: float
    sigma: float
    gain: float
    leakage: float


@dataclass(frozen=True)
class DSCConfig:
    """Three-step dynamic surface controller, eqs (30)-(50), and its networks (section VII.a)."""

    alpha1: float = 10.0
    alpha2: float = 3.0
    alpha3: float = 2.0
    tau2_s: float = 0.005
    tau3_s: float = 0.005
    V_norm_fps: float = 15160.0        # velocity normalisation of the network inputs (ERRATA E7)
    # Initial weights: "zero" (as printed: about an 11 deg elevator kick, ERRATA E10) or "trim":
    # minimum-norm weights that reproduce the trim pitch and trim elevator at t = 0.
    weight_init: str = "trim"
    # ERRATA E7: zeta_gf3 is printed 3-D for a 4-argument function; [-1, 1]^4 is used.
    gf1: RBFConfig = RBFConfig(3, 3, -1.0, 1.0, 3.0, 50.0, 0.001)   # g1^-1 f1, eq (33), eta_1
    g1: RBFConfig = RBFConfig(1, 5, -3.0, 3.0, 2.0, 50.0, 0.001)    # g1^-1, eq (34), eta_2
    gf3: RBFConfig = RBFConfig(4, 3, -1.0, 1.0, 6.0, 50.0, 0.001)   # g3^-1 f3, eq (46), eta_3
    g3: RBFConfig = RBFConfig(1, 5, 0.0, 0.8, 6.0, 50.0, 0.001)     # g3^-1, eq (47), eta_4


@dataclass(frozen=True)
class SMOConfig:
    """Sliding mode observer, eqs (78)-(81) and NN form (96)-(99), gains of sections VI, VII.b."""

    eta1_ob: float = 1.95     # [1/s]
    eta2_ob: float = 1.5      # [1/s]
    eta3_ob: float = 0.0001   # [rad/(ft s)]
    eta4_ob: float = 0.0082
    k_h: float = 1000.0       # [ft/s]
    k_q: float = 0.1          # [rad/s^2]
    k_gamma: float = 1.0      # [rad/s]
    k_alpha: float = 1.52     # [rad/s]
    phi_h_ft: float = 0.75    # boundary layer of sat(h~/Phi_h)
    phi_q_radps: float = 1.0  # boundary layer of sat(q~/Phi_q)
    V_norm_fps: float = 15160.0
    # Rate in (81)/(99): "q" (measured, as the error dynamics (89) assume; gives the poles of ERRATA E14,
    # -0.80 +- 0.52j) or "q_hat" (as printed in (81), (99) and (124); slow poles -1.37 and -0.23).
    alpha_rate_source: str = "q"
    # NN form (96)-(99): f_qc(gamma^, theta^, q, dE, V) and f_gammac(gamma^, theta^, V), section VII.b
    # qc: 2 centres per dimension (N = 32). The paper gives no count; with 3 (N = 243) the q^
    # adaptation loop has omega ~ sqrt(Gamma_qc |xi|^2) ~ 51 rad/s at damping ~0.016 and rings at 8 Hz.
    qc: RBFConfig = RBFConfig(5, 2, -0.2, 0.2, 2.0, 300.0, 0.001)    # Gamma_qc, eta_5
    gammac: RBFConfig = RBFConfig(3, 3, 0.0, 2.0, 2.0, 9000.0, 1e-5)  # Gamma_gammac, eta_6


@dataclass(frozen=True)
class UKFConfig:
    """Unscented Kalman filter estimator (fcs.law.estimation.ukf), paper units.

    State: V [ft/s], h [ft], gamma [rad], alpha [rad], q [rad/s] and five first-order Gauss-Markov
    parameters: k_aero, the relative error of rho S / m that scales lift, drag and thrust [-];
    b_gamma on gamma_dot [rad/s] (lift), b_q on q_dot [rad/s^2] (pitching moment), and the sensor
    biases b_theta on the INS pitch [rad] and b_gyro on the rate gyro [rad/s]. The mean is propagated
    at the loop rate (explicit Euler on the nominal model of fcs.law.estimation.onboard_model); the
    filterpy predict/update runs at `correct_rate_hz` on the measurement residuals averaged over the
    interval. 1 / (correct_rate_hz * dt_s) must be an integer.

    sigma_*: 1-sigma noise of one measurement sample (R is sigma^2 / samples averaged). The defaults
    suit the `ideal` sensors (float32 wire only); for other sensors set them from the datasheet
    (sim_bridge.tools.compare.campaign does this for the `realistic` preset).
    delay_*_s: measurement delay compensated in h(x): h(t - d) = h - d V sin(gamma),
    theta(t - d) = theta - d q.
    proc_*_rts: process noise of each kinematic state as its 1-sigma random-walk growth [unit/sqrt(s)].
    k_aero_sigma, bias_*_sigma: steady-state 1 sigma of each parameter; *_tau_s: its correlation time [s].
    init_sigma_*: initial 1 sigma after a reset (V, h, q start at the measurement, gamma at 0,
    alpha at trim.alpha_rad or theta - gamma when theta is measured; the parameters at 0 with their
    steady-state sigma).
    With V, h, q only, alpha and the lift scale are separable only through thrust changes and
    manoeuvres; in steady flight alpha rests on the lift model within the k_aero / b_gamma priors.
    ut_*: Merwe scaled sigma points (alpha, beta, kappa). engine_*: the nominal engine of eq (11),
    driven by the throttle command, gives the thrust of the process model (ERRATA E2).
    blend_time_s: each correction reaches the output linearly over this time (0: at once), so gamma^
    and alpha^ have no steps (the DSC differentiates them twice through its 5 ms filters); the filter's
    own mean jumps as usual. use_measured_q: output the gyro's q (as the SMOs do), not the filtered one.
    """

    correct_rate_hz: float = 50.0
    blend_time_s: float = 0.3
    use_measured_q: bool = True
    sigma_V_fps: float = 0.01
    sigma_h_ft: float = 0.01
    sigma_q_radps: float = 1.0e-5
    sigma_theta_rad: float = 1.0e-5
    delay_h_s: float = 0.0
    delay_theta_s: float = 0.0
    proc_V_fps_rts: float = 0.05
    proc_h_ft_rts: float = 0.01
    proc_gamma_rad_rts: float = 3.0e-5
    proc_alpha_rad_rts: float = 1.0e-5
    proc_q_radps_rts: float = 1.0e-4
    k_aero_sigma: float = 0.15
    k_aero_tau_s: float = 600.0
    bias_gamma_sigma_radps: float = 3.0e-4
    bias_gamma_tau_s: float = 20.0
    bias_q_sigma_radps2: float = 0.5
    bias_q_tau_s: float = 5.0
    bias_theta_sigma_rad: float = 1.0e-5
    bias_theta_tau_s: float = 600.0
    bias_gyro_sigma_radps: float = 1.0e-6
    bias_gyro_tau_s: float = 600.0
    init_sigma_V_fps: float = 1.0
    init_sigma_h_ft: float = 1.0
    init_sigma_gamma_rad: float = 0.01
    init_sigma_alpha_rad: float = 0.035
    init_sigma_q_radps: float = 1.0e-3
    ut_alpha: float = 1.0
    ut_beta: float = 2.0
    ut_kappa: float = 0.0
    engine_xi: float = 0.7
    engine_wn_radps: float = 20.0


@dataclass(frozen=True)
class TrimConfig:
    """The nominal trim the flight computer knows (ERRATA E1, V = 15060 ft/s, h = 110000 ft).

    The PI integrator starts at `throttle`; weight_init="trim" uses `elevator_rad`; the observers
    start at gamma = 0, alpha = `alpha_rad`.
    """

    alpha_rad: float = 0.031227
    elevator_rad: float = -0.006946
    throttle: float = 0.176189


@dataclass(frozen=True)
class FcsConfig:
    """The flight computer's whole configuration."""

    dt_s: float = 0.001
    estimator: str = "truth"  # truth | smo-model | smo-nn | ukf
    # Bumpless transfer: after safe mode or a warm restart the commands fade linearly from what the
    # vehicle applies (its actuator position feedback) to the controllers' over this time [s].
    transfer_time_s: float = 0.5
    trim: TrimConfig = field(default_factory=TrimConfig)
    altitude_filter: CommandFilterConfig = CommandFilterConfig(0.125, 0.5)
    speed_filter: CommandFilterConfig = CommandFilterConfig(1.0, 1.0)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
    pi: PIConfig = field(default_factory=PIConfig)
    dsc: DSCConfig = field(default_factory=DSCConfig)
    smo: SMOConfig = field(default_factory=SMOConfig)
    ukf: UKFConfig = field(default_factory=UKFConfig)


ESTIMATORS = ("truth", "smo-model", "smo-nn", "ukf")
WEIGHT_INITS = ("zero", "trim")


def smo_euler_dt_limit_s(smo: SMOConfig) -> float:
    """Largest explicit-Euler step for which the stiff h~ mode (eta1 + k_h/Phi_h, ERRATA E14) is stable."""
    return 2.0 / (smo.eta1_ob + smo.k_h / smo.phi_h_ft)


def _check(cfg: FcsConfig) -> None:
    def positive(key: str, v: float) -> None:
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{key} must be a positive finite number, got {v!r}")

    positive("dt_s", cfg.dt_s)
    positive("transfer_time_s", cfg.transfer_time_s)
    if cfg.estimator not in ESTIMATORS:
        raise ConfigError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {cfg.estimator!r}")
    for name in ("altitude_filter", "speed_filter"):
        f = getattr(cfg, name)
        positive(f"{name}.gain", f.gain)
        positive(f"{name}.pole_radps", f.pole_radps)
    positive("guidance.k_hf_per_s", cfg.guidance.k_hf_per_s)
    for k in ("kp_per_fps", "ki_per_fps_s"):
        v = getattr(cfg.pi, k)
        if not (math.isfinite(v) and v >= 0):
            raise ConfigError(f"pi.{k} must be >= 0, got {v!r}")
    if not cfg.pi.throttle_min <= cfg.trim.throttle <= cfg.pi.throttle_max:
        raise ConfigError("trim.throttle must lie within [pi.throttle_min, pi.throttle_max]")
    d = cfg.dsc
    for k in ("alpha1", "alpha2", "alpha3", "tau2_s", "tau3_s", "V_norm_fps"):
        positive(f"dsc.{k}", getattr(d, k))
    if d.weight_init not in WEIGHT_INITS:
        raise ConfigError(f"dsc.weight_init must be one of {', '.join(WEIGHT_INITS)}, got {d.weight_init!r}")
    nets = {"dsc.gf1": (d.gf1, 3), "dsc.g1": (d.g1, 1), "dsc.gf3": (d.gf3, 4), "dsc.g3": (d.g3, 1),
            "smo.qc": (cfg.smo.qc, 5), "smo.gammac": (cfg.smo.gammac, 3)}
    for key, (net, dims) in nets.items():
        if net.dims != dims:
            raise ConfigError(f"{key}.dims must be {dims} (the arguments of its function), got {net.dims}")
        if not (isinstance(net.centres_per_dim, int) and 1 <= net.centres_per_dim <= 9):
            raise ConfigError(f"{key}.centres_per_dim must be an integer in 1..9, got {net.centres_per_dim!r}")
        if not net.hi > net.lo:
            raise ConfigError(f"{key}.hi must be greater than {key}.lo")
        positive(f"{key}.sigma", net.sigma)
        positive(f"{key}.gain", net.gain)
        if not (math.isfinite(net.leakage) and net.leakage >= 0):
            raise ConfigError(f"{key}.leakage must be >= 0, got {net.leakage!r}")
    s = cfg.smo
    if s.alpha_rate_source not in ("q", "q_hat"):
        raise ConfigError(f"smo.alpha_rate_source must be 'q' or 'q_hat', got {s.alpha_rate_source!r}")
    for k in ("eta1_ob", "eta2_ob", "eta3_ob", "eta4_ob", "k_h", "k_q", "k_gamma", "k_alpha",
              "phi_h_ft", "phi_q_radps", "V_norm_fps"):
        positive(f"smo.{k}", getattr(s, k))
    if cfg.estimator.startswith("smo") and cfg.dt_s > smo_euler_dt_limit_s(s):
        raise ConfigError(
            f"dt_s = {cfg.dt_s} s is above the observer's stability limit "
            f"{smo_euler_dt_limit_s(s):.6f} s (explicit Euler on the eta1 + k_h/Phi_h mode, ERRATA E14)")
    _check_ukf(cfg)


def ukf_correction_period_steps(cfg: FcsConfig) -> int:
    """Loop steps per UKF correction, 1 / (ukf.correct_rate_hz * dt_s), rounded."""
    return max(1, int(round(1.0 / (cfg.ukf.correct_rate_hz * cfg.dt_s))))


def _check_ukf(cfg: FcsConfig) -> None:
    u = cfg.ukf
    for f in dataclasses.fields(u):
        v = getattr(u, f.name)
        if isinstance(v, bool):
            continue
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ConfigError(f"ukf.{f.name} must be a finite number, got {v!r}")
        if f.name.startswith(("delay_", "blend_", "ut_beta", "ut_kappa")):
            if not v >= 0:
                raise ConfigError(f"ukf.{f.name} must be >= 0, got {v!r}")
        elif not v > 0:
            raise ConfigError(f"ukf.{f.name} must be positive, got {v!r}")
    for k in ("delay_h_s", "delay_theta_s", "blend_time_s"):
        if getattr(u, k) > 1.0:
            raise ConfigError(f"ukf.{k} must be at most 1 s, got {getattr(u, k)!r}")
    if u.ut_alpha > 1.0:
        raise ConfigError(f"ukf.ut_alpha must lie in (0, 1], got {u.ut_alpha!r}")
    if cfg.estimator == "ukf":
        ratio = 1.0 / (u.correct_rate_hz * cfg.dt_s)
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise ConfigError(
                f"ukf.correct_rate_hz = {u.correct_rate_hz} Hz must divide the loop rate {1.0 / cfg.dt_s:g} Hz "
                f"(1 / (correct_rate_hz * dt_s) = {ratio:.6g} is not a whole number of loop steps)")


def _merge(obj, overrides: dict, prefix: str):
    """A copy of dataclass `obj` with `overrides` applied recursively; refuses unknown keys and types."""
    if not isinstance(overrides, dict):
        raise ConfigError(f"{prefix.rstrip('.') or 'config'} must be a table, got {overrides!r}")
    kinds = {f.name: f for f in dataclasses.fields(obj)}
    changes = {}
    for key, value in overrides.items():
        dotted = prefix + key
        if key not in kinds:
            raise ConfigError(f"unknown key {dotted!r}; known: {', '.join(kinds)}")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            changes[key] = _merge(current, value, dotted + ".")
        elif isinstance(current, bool) or isinstance(value, bool):
            if type(value) is not type(current):
                raise ConfigError(f"{dotted} must be {type(current).__name__}, got {value!r}")
            changes[key] = value
        elif isinstance(current, (int, float)) and not isinstance(current, bool):
            if not isinstance(value, (int, float)):
                raise ConfigError(f"{dotted} must be a number, got {value!r}")
            if isinstance(current, int) and not isinstance(value, int):
                raise ConfigError(f"{dotted} must be an integer, got {value!r}")
            if not (math.isfinite(value) and abs(value) <= MAX_OVERRIDE):
                raise ConfigError(f"{dotted} must be a finite number within +-{MAX_OVERRIDE:g}, got {value!r}")
            changes[key] = type(current)(value)
        elif isinstance(current, str):
            if not isinstance(value, str):
                raise ConfigError(f"{dotted} must be a string, got {value!r}")
            changes[key] = value
        else:
            raise ConfigError(f"{dotted} cannot be overridden")
    return dataclasses.replace(obj, **changes)


def load_config(overrides: dict | None = None, base: FcsConfig | None = None) -> FcsConfig:
    """The configuration `base` (default: the paper's) with `overrides` applied and checked."""
    cfg = _merge(base or FcsConfig(), overrides or {}, "")
    _check(cfg)
    return cfg
