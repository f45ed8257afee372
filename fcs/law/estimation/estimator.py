"""One estimator interface (`Estimator`) with interchangeable implementations selected by name.

Per cycle the flight computer calls `sync(n, dt_s)` if n cycles were missed (propagate over them,
commands held), `output(sample, est, lag)` (the estimate for this cycle, used by the controllers)
and, once the commands are known, `advance(sample, elevator_rad, throttle, dt_s, lag, fresh)`
(propagate to the next cycle). `lag` is how many cycles the sample is older than the cycle (0 when it
is on time); `fresh` is False when the sample was already used (a real-time cycle whose own sample has
not arrived): then the estimators only propagate their model, and an old measurement is extrapolated
to the cycle's time, so every estimate keeps the vehicle's time base. With lag 0 and fresh samples
the calls are those of a plain per-sample loop. An estimator with a slow task (the UKF's filterpy
correction) has `correct_rate_hz > 0`; the executive runs `correct(tick)` at that rate after the
control task (the flight computer's `estimator_task`). Implementations:
  - `truth`: the full state of section IV, read from the sample (gamma and alpha measured);
  - `smo-model`: eqs (78)-(81); `smo-nn`: eqs (96)-(99) (fcs.law.estimation.smo);
  - `ukf`: a filterpy unscented Kalman filter (fcs.law.estimation.ukf).
"""
from __future__ import annotations

import math
from typing import Protocol

from fcs.law.config import FcsConfig
from fcs.law.estimation.smo import ModelSMO, NNSMO
from fcs.law.records import VALID_FULL_STATE, VALID_SMO, VALID_THETA, SensorSample


class Estimate:
    """The state the controllers use: gamma, alpha, theta = alpha + gamma [rad], q [rad/s], h [ft],
    V [ft/s]; and the observer's own h^ [ft], q^ [rad/s] (telemetry; the measurement for truth)."""

    __slots__ = ("gamma_rad", "alpha_rad", "theta_rad", "q_radps", "h_ft", "V_fps", "h_hat_ft", "q_hat_radps")

    def __init__(self) -> None:
        self.gamma_rad = self.alpha_rad = self.theta_rad = 0.0
        self.q_radps = self.h_ft = self.V_fps = 0.0
        self.h_hat_ft = self.q_hat_radps = 0.0


class Estimator(Protocol):
    """What the flight computer needs of an estimator (no other attribute is ever probed)."""

    name: str
    required_valid: int      # valid bits a sample must carry for this estimator
    frozen: bool             # safe mode: no adaptation (the states still propagate)
    correct_rate_hz: float   # rate of the slow task `correct` [Hz]; 0.0: none

    @property
    def correction_due(self) -> bool: ...
    def reset(self, s: SensorSample) -> None: ...
    def sync(self, n: int, dt_s: float) -> None: ...
    def output(self, s: SensorSample, est: Estimate, lag: int = 0) -> None: ...
    def advance(self, s: SensorSample, elevator_rad: float, throttle: float, dt_s: float,
                lag: int = 0, fresh: bool = True) -> None: ...
    def reseed(self, s: SensorSample) -> None: ...
    def correct(self, tick: int) -> bool: ...
    def take_reset_event(self) -> bool: ...
    def state(self) -> dict: ...
    def set_state(self, d: dict) -> None: ...
    def networks(self) -> dict: ...


class _NoSlowTask:
    """The slow-task part of `Estimator` for estimators that have none."""

    correct_rate_hz = 0.0
    correction_due = False

    def correct(self, tick: int) -> bool:
        return False

    def take_reset_event(self) -> bool:
        return False


class TruthEstimator(_NoSlowTask):
    """The measured full state (section IV), as measured: a cycle run on an old sample holds it (the
    full state has no model to predict with; one tick of hold is 1e-6 rad of gamma at Mach 15)."""

    name = "truth"
    required_valid = VALID_FULL_STATE & ~VALID_THETA  # theta is derived, not needed

    def __init__(self, dt_s: float = 0.001) -> None:
        self.frozen = False
        self.dt_s = dt_s

    def reset(self, s: SensorSample) -> None:
        pass

    def sync(self, n: int, dt_s: float) -> None:
        pass

    def output(self, s: SensorSample, est: Estimate, lag: int = 0) -> None:
        est.gamma_rad = s.gamma_rad
        est.alpha_rad = s.alpha_rad
        est.theta_rad = s.alpha_rad + s.gamma_rad
        est.q_radps = est.q_hat_radps = s.q_radps
        est.h_ft = est.h_hat_ft = s.h_ft
        est.V_fps = s.V_fps

    def advance(self, s: SensorSample, elevator_rad: float, throttle: float, dt_s: float,
                lag: int = 0, fresh: bool = True) -> None:
        pass

    def reseed(self, s: SensorSample) -> None:
        pass

    def state(self) -> dict:
        return {}

    def set_state(self, d: dict) -> None:
        pass

    def networks(self) -> dict:
        return {}


class SMOEstimator(_NoSlowTask):
    """Wraps a sliding mode observer; starts at the measured h, q and the given trim gamma, alpha."""

    required_valid = VALID_SMO

    def __init__(self, observer, gamma0_rad: float, alpha0_rad: float) -> None:
        self.obs = observer
        self.name = observer.name
        self._gamma0 = gamma0_rad
        self._alpha0 = alpha0_rad
        self._V = self._dE = self._beta = 0.0   # last V and commands (for stale and missed cycles)
        self._h_m = self._q_m = self._q_dot_m = 0.0   # last measured h, q and q^' then
        self._age_s = 0.0                          # how old that measurement is [s]
        self._dt_hint = 0.001                      # the cycle [s] (set by advance)

    @property
    def frozen(self) -> bool:
        return self.obs.frozen

    @frozen.setter
    def frozen(self, value: bool) -> None:
        self.obs.frozen = value

    def reset(self, s: SensorSample) -> None:
        self.obs.reset(s.h_ft, s.q_radps, self._gamma0, self._alpha0)
        self._V, self._h_m, self._q_m, self._q_dot_m, self._age_s = s.V_fps, s.h_ft, s.q_radps, 0.0, 0.0

    def sync(self, n: int, dt_s: float) -> None:
        """Missed cycles: commands held, the last measurement extrapolated (see `_predict`)."""
        for _ in range(n):
            self._predict(dt_s)

    def output(self, s: SensorSample, est: Estimate, lag: int = 0) -> None:
        o = self.obs
        est.gamma_rad = o.gamma_hat
        est.alpha_rad = o.alpha_hat
        est.theta_rad = o.gamma_hat + o.alpha_hat
        if lag:   # the measurement is old: carried to the cycle's time along the observer's rates (the
            age = lag * self._dt_hint     # controllers see the measurement's q, h as on fresh cycles)
            est.q_radps = s.q_radps + age * self._q_dot_m
            est.h_ft = s.h_ft + age * s.V_fps * math.sin(o.gamma_hat)
        else:
            est.q_radps = s.q_radps
            est.h_ft = s.h_ft
        est.V_fps = s.V_fps
        est.h_hat_ft = o.h_hat
        est.q_hat_radps = o.q_hat

    def advance(self, s: SensorSample, elevator_rad: float, throttle: float, dt_s: float,
                lag: int = 0, fresh: bool = True) -> None:
        """Injection of a fresh measurement; one `lag` cycles old is first extrapolated to the cycle's
        time with the observer's rates (h + age V sin(gamma^), q + age q^'). A stale cycle (no new
        sample) predicts."""
        self._dE, self._beta = elevator_rad, throttle
        self._dt_hint = dt_s
        if not fresh:
            self._predict(dt_s)
            return
        o = self.obs
        self._V = s.V_fps
        if lag:
            age = lag * dt_s
            o.advance(s.V_fps, s.h_ft + age * s.V_fps * math.sin(o.gamma_hat), s.q_radps + age * o.q_dot,
                      elevator_rad, throttle, dt_s)
        else:
            o.advance(s.V_fps, s.h_ft, s.q_radps, elevator_rad, throttle, dt_s)
        self._h_m, self._q_m, self._q_dot_m, self._age_s = s.h_ft, s.q_radps, o.q_dot, lag * dt_s

    def _predict(self, dt_s: float) -> None:
        """One step without a new sample: the last measurement carried forward along the observer's
        own rates (h_m + age V sin(gamma^), q_m + age q^'_m) is injected, the networks do not adapt.
        The innovation then decays through the observer's own injection loop: holding the last
        injection instead would over-correct by k_h / Phi_h * gap (10x for an 8 ms gap)."""
        o = self.obs
        self._age_s += dt_s
        age = self._age_s
        o.advance(self._V, self._h_m + age * self._V * math.sin(o.gamma_hat), self._q_m + age * self._q_dot_m,
                  self._dE, self._beta, dt_s, adapt=False)

    def reseed(self, s: SensorSample) -> None:
        """After a sensor outage: h^, q^ from the measurements, gamma^, alpha^ kept (no bump)."""
        self.obs.reseed(s.h_ft, s.q_radps)

    def state(self) -> dict:
        return self.obs.state()

    def set_state(self, d: dict) -> None:
        self.obs.set_state(d)

    def networks(self) -> dict:
        return self.obs.networks()


def make_estimator(cfg: FcsConfig, gamma0_rad: float = 0.0, alpha0_rad: float = 0.031227) -> Estimator:
    """The estimator named by cfg.estimator; SMOs start at (gamma0, alpha0), the nominal trim."""
    if cfg.estimator == "truth":
        return TruthEstimator(cfg.dt_s)
    if cfg.estimator == "smo-model":
        return SMOEstimator(ModelSMO(cfg.smo), gamma0_rad, alpha0_rad)
    if cfg.estimator == "smo-nn":
        return SMOEstimator(NNSMO(cfg.smo, cfg.dt_s), gamma0_rad, alpha0_rad)
    if cfg.estimator == "ukf":
        from fcs.law.estimation.ukf import UKFEstimator  # filterpy (and scipy.stats): 0.3-1 s, only for the UKF
        return UKFEstimator(cfg, auto_correct=False)  # its correction is a task of its own
    raise ValueError(f"unknown estimator {cfg.estimator!r}")
