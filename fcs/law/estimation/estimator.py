"""One estimator interface (`Estimator`) with interchangeable implementations selected by name.

Per sample the flight computer calls `output(sample, est)` (the estimate for this sample, used by
the controllers) and, once the commands are known, `advance(sample, elevator_rad, throttle, dt_s)`
(propagate to the next sample). An estimator with a slow task (the UKF's filterpy correction) has
`correct_rate_hz > 0`; the executive runs `correct(tick)` at that rate after the control task (the
flight computer's `estimator_task`). Implementations:
  - `truth`: the full state of section IV, read from the sample (gamma and alpha measured);
  - `smo-model`: eqs (78)-(81); `smo-nn`: eqs (96)-(99) (fcs.law.estimation.smo);
  - `ukf`: a filterpy unscented Kalman filter (fcs.law.estimation.ukf).
"""
from __future__ import annotations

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
    def output(self, s: SensorSample, est: Estimate) -> None: ...
    def advance(self, s: SensorSample, elevator_rad: float, throttle: float, dt_s: float) -> None: ...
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
    name = "truth"
    required_valid = VALID_FULL_STATE & ~VALID_THETA  # theta is derived, not needed

    def __init__(self) -> None:
        self.frozen = False

    def reset(self, s: SensorSample) -> None:
        pass

    def output(self, s: SensorSample, est: Estimate) -> None:
        est.gamma_rad = s.gamma_rad
        est.alpha_rad = s.alpha_rad
        est.theta_rad = s.alpha_rad + s.gamma_rad
        est.q_radps = est.q_hat_radps = s.q_radps
        est.h_ft = est.h_hat_ft = s.h_ft
        est.V_fps = s.V_fps

    def advance(self, s: SensorSample, elevator_rad: float, throttle: float, dt_s: float) -> None:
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

    @property
    def frozen(self) -> bool:
        return self.obs.frozen

    @frozen.setter
    def frozen(self, value: bool) -> None:
        self.obs.frozen = value

    def reset(self, s: SensorSample) -> None:
        self.obs.reset(s.h_ft, s.q_radps, self._gamma0, self._alpha0)

    def output(self, s: SensorSample, est: Estimate) -> None:
        o = self.obs
        est.gamma_rad = o.gamma_hat
        est.alpha_rad = o.alpha_hat
        est.theta_rad = o.gamma_hat + o.alpha_hat
        est.q_radps = s.q_radps
        est.h_ft = s.h_ft
        est.V_fps = s.V_fps
        est.h_hat_ft = o.h_hat
        est.q_hat_radps = o.q_hat

    def advance(self, s: SensorSample, elevator_rad: float, throttle: float, dt_s: float) -> None:
        self.obs.advance(s.V_fps, s.h_ft, s.q_radps, elevator_rad, throttle, dt_s)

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
        return TruthEstimator()
    if cfg.estimator == "smo-model":
        return SMOEstimator(ModelSMO(cfg.smo), gamma0_rad, alpha0_rad)
    if cfg.estimator == "smo-nn":
        return SMOEstimator(NNSMO(cfg.smo, cfg.dt_s), gamma0_rad, alpha0_rad)
    if cfg.estimator == "ukf":
        from fcs.law.estimation.ukf import UKFEstimator  # filterpy (and scipy.stats): 0.3-1 s, only for the UKF
        return UKFEstimator(cfg, auto_correct=False)  # its correction is a task of its own
    raise ValueError(f"unknown estimator {cfg.estimator!r}")
