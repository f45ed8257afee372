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

from fcs.law.config_estimators import RBFConfig, SMOConfig, UKFConfig  # noqa: F401 (re-exported)
from fcs.law.hardware import (ACTUATORS, DATASHEETS, ActuatorKnowledge, SensorDatasheet, check_actuators,
                          check_datasheet)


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
    """Flight-path demand of eq (24): gamma_d = asin(-k_hf (h - h_d) / V) (law "paper"), or with the
    filtered demand's rate fed forward, asin((h_d' - k_hf (h - h_d)) / V) (law "feedforward")."""

    k_hf_per_s: float = 0.15
    law: str = "paper"


@dataclass(frozen=True)
class PIConfig:
    """PI airspeed controller (section VII.a, ERRATA E6): speed error in ft/s, throttle as a fraction."""

    kp_per_fps: float = 0.6
    ki_per_fps_s: float = 0.8
    throttle_min: float = 0.0          # anti-windup: command clamped here and integration stopped
    throttle_max: float = 2.0


@dataclass(frozen=True)
class CommandFilteredConfig:
    """The limit-aware DSC (fcs.law.control.dsc_limited): second-order command filters with magnitude and
    rate limits in place of the 5 ms filters (38), (42), compensated tracking errors for the update
    laws (command-filtered backstepping, Farrell et al. 2009), the elevator within the actuator's
    position and rate limits, and a start-up fade from the trim elevator.

    wn2/wn3: natural frequencies of the pitch and pitch-rate command filters [rad/s], zeta their
    damping; theta_rate_limit: |theta_c'| [rad/s]; q_limit: |q_c| [rad/s]; q_rate_limit: |q_c'|
    [rad/s^2]; startup_fade_s: the elevator goes from the trim elevator to the law's over this time
    (adaptation held meanwhile); compensate: the compensated errors v_i = S_i - xi_i drive the networks.
    """

    wn2_radps: float = 15.0
    wn3_radps: float = 15.0
    zeta: float = 1.0
    theta_rate_limit_radps: float = 0.17   # 10 deg/s
    q_limit_radps: float = 0.17            # 10 deg/s
    q_rate_limit_radps2: float = 0.52      # 30 deg/s^2
    startup_fade_s: float = 1.0
    compensate: bool = True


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
    # "paper": (30)-(50) as printed; "limit-aware": fcs.law.control.dsc_limited; "auto": limit-aware when
    # the flight computer knows of actuator limits (fcs.law.config.FcsConfig.actuators), else paper.
    law: str = "auto"
    cf: CommandFilteredConfig = field(default_factory=CommandFilteredConfig)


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
    # "compiled": each control cycle one numba call (fcs.law.kernels); "reference": the pure NumPy/Python
    # law (fcs.law.flight_computer.FlightComputer), the checked reference the compiled one is tested against.
    kernels: str = "compiled"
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
    datasheet: SensorDatasheet = field(default_factory=SensorDatasheet)   # fcs.law.hardware
    actuators: ActuatorKnowledge = field(default_factory=ActuatorKnowledge)

    @property
    def dsc_law(self) -> str:
        """The DSC law in use: dsc.law, with "auto" resolved from the known actuator limits."""
        if self.dsc.law != "auto":
            return self.dsc.law
        return "paper" if self.actuators.is_ideal else "limit-aware"


ESTIMATORS = ("truth", "smo-model", "smo-nn", "ukf")
KERNELS = ("compiled", "reference")
WEIGHT_INITS = ("zero", "trim")
DSC_LAWS = ("auto", "paper", "limit-aware")
GUIDANCE_LAWS = ("paper", "feedforward")
PRESET_TABLES = {"datasheet": DATASHEETS, "actuators": ACTUATORS}  # tables that take `preset = "..."`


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
    if cfg.kernels not in KERNELS:
        raise ConfigError(f"kernels must be one of {', '.join(KERNELS)}, got {cfg.kernels!r}")
    for name in ("altitude_filter", "speed_filter"):
        f = getattr(cfg, name)
        positive(f"{name}.gain", f.gain)
        positive(f"{name}.pole_radps", f.pole_radps)
    positive("guidance.k_hf_per_s", cfg.guidance.k_hf_per_s)
    if cfg.guidance.law not in GUIDANCE_LAWS:
        raise ConfigError(f"guidance.law must be one of {', '.join(GUIDANCE_LAWS)}, got {cfg.guidance.law!r}")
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
    if d.law not in DSC_LAWS:
        raise ConfigError(f"dsc.law must be one of {', '.join(DSC_LAWS)}, got {d.law!r}")
    for k in ("wn2_radps", "wn3_radps", "zeta", "theta_rate_limit_radps", "q_limit_radps", "q_rate_limit_radps2"):
        positive(f"dsc.cf.{k}", getattr(d.cf, k))
    if not (math.isfinite(d.cf.startup_fade_s) and 0.0 <= d.cf.startup_fade_s <= 10.0):
        raise ConfigError(f"dsc.cf.startup_fade_s must lie in [0, 10] s, got {d.cf.startup_fade_s!r}")
    if max(d.cf.wn2_radps, d.cf.wn3_radps) * cfg.dt_s > 0.5:
        raise ConfigError("dsc.cf.wn2_radps and wn3_radps must be at most 0.5 / dt_s (the filters are stepped at dt_s)")
    try:
        check_datasheet(cfg.datasheet)
        check_actuators(cfg.actuators)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    a = cfg.actuators
    if not (max(a.throttle_min, cfg.pi.throttle_min) <= cfg.trim.throttle <= min(a.throttle_max, cfg.pi.throttle_max)):
        raise ConfigError("trim.throttle must lie within the throttle limits (pi.throttle_*, actuators.throttle_*)")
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


def _apply_presets(base: FcsConfig, overrides: dict) -> tuple[FcsConfig, dict]:
    """`preset = "name"` in the datasheet / actuators tables: start that table from the preset."""
    out = dict(overrides)
    for key, presets in PRESET_TABLES.items():
        t = out.get(key)
        if isinstance(t, dict) and "preset" in t:
            t = dict(t)
            name = t.pop("preset")
            if name not in presets:
                raise ConfigError(f"{key}.preset must be one of {', '.join(presets)}, got {name!r}")
            base = dataclasses.replace(base, **{key: presets[name]})
            out[key] = t
    return base, out


def load_config(overrides: dict | None = None, base: FcsConfig | None = None) -> FcsConfig:
    """The configuration `base` (default: the paper's) with `overrides` applied and checked."""
    base, overrides = _apply_presets(base or FcsConfig(), overrides or {})
    cfg = _merge(base, overrides, "")
    _check(cfg)
    return cfg
