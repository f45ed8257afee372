"""UKF estimator: a filterpy 2.0 UnscentedKalmanFilter on the nominal longitudinal model, beside the SMOs.

Model and state (fcs.law.estimation.ukf_model, nominal constants only): V, h, gamma, alpha, q, the
aerodynamic scale error k_a of rho S / m, the biases b_gamma (lift), b_q (pitching moment) and the
sensor biases b_theta, b_gyro, all first-order Gauss-Markov. Measured: V, h, q, and the INS pitch
theta when the sample's VALID_THETA bit is set. Two rates:
  - every loop step (`advance`, 1 kHz): the estimator's own input check, the residuals of the sample
    against the propagated mean are summed, and the mean is propagated by one explicit-Euler step with
    the elevator and the nominal engine's thrust (plain floats, nothing allocated);
  - every 1 / correct_rate_hz (`correct(tick)`, default 50 Hz): filterpy `predict` over the interval
    (sigma points propagated by Heun around the fine mean: fx(s) = x_fine + F(s) - F(x_post), so the
    centre point lands exactly on the 1 kHz mean), then `update` with the interval-averaged measurement
    (z = h(x_prior) + mean residual, R = sigma^2 / samples). filterpy allocates here; it is the slow task.
`advance` calls `correct` itself on the right steps (after the sample's residual, before propagating)
unless built with auto_correct=False; then the caller schedules `correct` between two `advance` calls
(see `correction_due`, `correct_rate_hz`). The output carries each correction in linearly over
blend_time_s, so gamma^ and alpha^ have no steps (the filter's own mean jumps as usual).

Observability (see ukf_model): with V, h, q only, alpha rests on the lift model with its scale k_a,
which thrust changes and manoeuvres reveal; b_q is kept loose, the moment model is not trusted for
alpha (C_M,alpha changes sign on the corner plant, ERRATA E4); with theta, alpha = theta - gamma - b_theta.

Health: a sample with a missing channel, a non-finite or an out-of-bounds value is rejected and
counted (`input_rejects`) and never reaches the filter; if the covariance (or the state) becomes
non-finite or not positive definite, or the mean's speed is not physical, the filter re-initialises
from the last good measurement, counts it (`covariance_resets`) and raises `reset_event` (read and
clear with `take_reset_event()`). Missed sample steps are propagated with the held commands.
"""
from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from fcs.law.config import FcsConfig, ukf_correction_period_steps
from fcs.law.estimation import onboard_model as om
from fcs.law.input_check import check_sample
from fcs.law.estimation.ukf_blend import OutputBlend
from fcs.law.estimation.ukf_interval import CorrectionInterval
from fcs.law.estimation.ukf_records import LastGood, PredictInputs, UKFHealth, UKFNoise
from fcs.law.estimation.ukf_tuning import ukf_tuning
from fcs.law.estimation.ukf_model import (IX_ALPHA, IX_BGYRO, IX_BTH, IX_GAMMA, IX_H, IX_Q, IX_V, N_X,
                                      NominalEngine, derivative, measurement, process_noise_diag,
                                      propagate_heun)
from fcs.law.records import VALID_SMO, VALID_THETA, SensorSample

MAX_CATCH_UP_STEPS = 1000  # missed samples (step gap) propagated with the held commands, at most
N_OUT = 5                  # output states V, h, gamma, alpha, q (indices 0..4 of the state)


class UKFEstimator:
    """The `ukf` estimator of make_estimator; auto_correct=False leaves `correct` to the caller."""

    name = "ukf"
    required_valid = VALID_SMO

    def __init__(self, cfg: FcsConfig, auto_correct: bool = True) -> None:
        u = self.tuning = ukf_tuning(cfg)     # cfg.ukf with the sensor datasheet applied
        self.cfg = cfg
        self._use_measured_q = u.use_measured_q
        self.dt_s = cfg.dt_s
        self.period_steps = ukf_correction_period_steps(cfg)
        self.blend_steps = int(round(u.blend_time_s / cfg.dt_s))
        self.auto_correct = auto_correct
        self.frozen = False
        self.initialised = False               # set by the first good sample (reset or advance)
        nz = self.noise = UKFNoise(u)
        self.P0 = np.diag([u.init_sigma_V_fps ** 2, u.init_sigma_h_ft ** 2, u.init_sigma_gamma_rad ** 2,
                           u.init_sigma_alpha_rad ** 2, u.init_sigma_q_radps ** 2, *nz.bias_var])
        points = MerweScaledSigmaPoints(N_X, alpha=u.ut_alpha, beta=u.ut_beta, kappa=u.ut_kappa)
        self.ukf = UnscentedKalmanFilter(dim_x=N_X, dim_z=3, dt=self.period_steps * self.dt_s,
                                         hx=self._hx, fx=self._fx, points=points)
        self.ukf.P = self.P0.copy()
        self.engine = NominalEngine(u.engine_xi, u.engine_wn_radps, cfg.trim.throttle)
        self.xf = [0.0] * N_X                  # the filter's mean at the present sample
        self.xf[IX_ALPHA] = cfg.trim.alpha_rad
        self._blend = OutputBlend(N_OUT, max(1, self.blend_steps))   # corrections into the output
        self._off = self._blend.off            # output offset still to blend in (V, h, gamma, alpha, q)
        self._iv = CorrectionInterval(nz.delay_h, nz.delay_theta)   # since the last correction
        self._last_dE = cfg.trim.elevator_rad
        self._last_thr = cfg.trim.throttle
        self._d = (0.0,) * N_X                 # the mean's derivative at the last step (extrapolation)
        self._next_step: int | None = None
        self.good = LastGood()
        self._pred = PredictInputs()           # F(x_post), the fine mean, the mean commands: fx's inputs
        self.health = UKFHealth()

    # -- scheduling ----------------------------------------------------------------------------
    @property
    def correct_rate_hz(self) -> float:
        """Rate of `correct` [Hz] (a whole divisor of the loop rate)."""
        return 1.0 / (self.period_steps * self.dt_s)

    @property
    def correction_due(self) -> bool:
        """True once a full correction interval has been propagated since the last correction."""
        return self._iv.n_prop >= self.period_steps

    def take_reset_event(self) -> bool:
        """True once after each covariance reset (for a telemetry event); clears the flag."""
        h = self.health
        ev = h.reset_event
        h.reset_event = False
        return ev

    # the health counters the rest of the code reads (UKFHealth has them all)
    input_rejects = property(lambda self: self.health.input_rejects)
    covariance_resets = property(lambda self: self.health.covariance_resets)
    corrections = property(lambda self: self.health.corrections)

    # -- input check ---------------------------------------------------------------------------
    def check(self, s: SensorSample) -> int:
        """-1 if the filter may use sample `s`, else a REJECT_* reason (not counted here)."""
        return check_sample(s, VALID_SMO)

    # -- estimator interface -------------------------------------------------------------------
    def reset(self, s: SensorSample) -> None:
        """Start from sample `s`: V, h, q measured, gamma 0, alpha at trim (or theta - gamma).

        If `s` fails the check, the last good sample is used; with none yet, the filter waits
        (no propagation) for the first good sample.
        """
        if self.check(s) < 0:
            self._remember(s)
        self._next_step = s.step
        self.initialised = self.good.have
        if self.initialised:
            self._init_state(blend=False)

    def sync(self, n: int, dt_s: float) -> None:
        """n missed cycles: propagate over them with the commands held (the mean keeps the time base)."""
        if self._next_step is not None and self.initialised:
            self._catch_up(self._next_step + n, dt_s)

    def output(self, s: SensorSample, est, lag: int = 0) -> None:
        x, o = self.xf, self._off
        est.V_fps = x[IX_V] - o[IX_V]
        est.h_ft = x[IX_H] - o[IX_H]
        est.gamma_rad = x[IX_GAMMA] - o[IX_GAMMA]
        est.alpha_rad = x[IX_ALPHA] - o[IX_ALPHA]
        est.theta_rad = est.gamma_rad + est.alpha_rad
        est.h_hat_ft = est.h_ft
        est.q_hat_radps = x[IX_Q] - o[IX_Q]
        if self._use_measured_q and self.check(s) < 0:
            est.q_radps = s.q_radps + lag * self.dt_s * self._d[IX_Q] if lag else s.q_radps
        else:
            est.q_radps = x[IX_Q] - o[IX_Q]

    def advance(self, s: SensorSample, elevator_rad: float, throttle: float, dt_s: float,
                lag: int = 0, fresh: bool = True) -> None:
        """Use sample `s` (if fresh and it passes the check) and propagate to the next cycle.

        The cycle is sample step + lag; a sample `lag` cycles old is compared with the mean taken back
        by lag * dt along its last derivative (the delays of the measurement model grow by as much)."""
        if not fresh:
            if self.initialised:
                self._catch_up(s.step + lag, dt_s)
                self._propagate(elevator_rad, throttle, dt_s)
                self._next_step = s.step + lag + 1
            return
        reason = self.check(s)
        if not self.initialised:
            if reason >= 0:
                self.health.input_rejects[reason] += 1
                self._next_step = s.step + 1
                return
            self._remember(s)
            self._init_state(blend=False)
            self.initialised = True
            self._next_step = s.step + lag
        now = s.step + lag
        self._catch_up(now, dt_s)
        if reason >= 0:
            self.health.input_rejects[reason] += 1
        else:
            self._remember(s)
            self._iv.add_sample(s, self.xf, self._d, lag * dt_s)
        if self.auto_correct and self._iv.n_prop >= self.period_steps:
            self.correct(now)
        self._propagate(elevator_rad, throttle, dt_s)
        self._next_step = now + 1

    def networks(self) -> dict:
        return {}

    # -- outages and warm restarts -------------------------------------------------------------
    def reseed(self, s: SensorSample) -> None:
        """After a sensor outage or a warm restart: V, h, q from the measurements, gamma^, alpha^ and
        the model parameters kept (no bump); V, h, q get their initial covariance again. The sample
        steps missed in between are not propagated (the step count restarts at `s`)."""
        self._next_step = s.step
        self._clear_interval()
        if self.check(s) >= 0:
            return   # nothing to seed from: the next good sample continues from the kept mean
        self._remember(s)
        x = self.xf
        x[IX_V], x[IX_H], x[IX_Q] = s.V_fps, s.h_ft, s.q_radps - x[IX_BGYRO]
        P = self.ukf.P if self._healthy(self.ukf.x, self.ukf.P) else self.P0.copy()
        for i in (IX_V, IX_H, IX_Q):
            P[i, :] = 0.0
            P[:, i] = 0.0
            P[i, i] = self.P0[i, i]
        self.ukf.P = P
        self.ukf.x = np.array(x)
        self._blend.clear()
        self.initialised = True

    def state(self) -> dict:
        """The filter's mean, covariance and nominal-engine state, for a checkpoint (allocates)."""
        return {"x": self.ukf.x.copy(), "P": self.ukf.P.copy(), "xf": np.array(self.xf),
                "engine": np.array([self.engine.beta, self.engine.beta_dot])}

    def set_state(self, d: dict) -> None:
        """Restore `state()`; a shape, a non-finite value or a covariance that is not positive definite
        is refused with ValueError (nothing is changed). Call `reseed` with the next sample."""
        try:
            x = np.array(d["x"], dtype=float).reshape(-1)
            P = np.array(d["P"], dtype=float)
            xf = np.array(d["xf"], dtype=float).reshape(-1)
            eng = np.array(d["engine"], dtype=float).reshape(-1)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"ukf state: missing or malformed entry ({exc})") from exc
        if x.shape != (N_X,) or xf.shape != (N_X,) or P.shape != (N_X, N_X) or eng.shape != (2,):
            raise ValueError(f"ukf state: expected x, xf ({N_X},), P ({N_X}, {N_X}), engine (2,); got "
                             f"{x.shape}, {xf.shape}, {P.shape}, {eng.shape}")
        if not (self._healthy(x, P) and np.all(np.isfinite(xf)) and np.all(np.isfinite(eng))):
            raise ValueError("ukf state: non-finite values or a covariance that is not positive definite")
        self.ukf.x, self.ukf.P = x, P
        for i in range(N_X):
            self.xf[i] = float(xf[i])
        self.engine.beta, self.engine.beta_dot = float(eng[0]), float(eng[1])
        self._clear_interval()
        self._blend.clear()
        self._next_step = None
        self.initialised = True

    # -- the slow task -------------------------------------------------------------------------
    def correct(self, tick: int) -> bool:
        """filterpy predict over the propagated interval, then update with its averaged measurement.

        Returns False if there is nothing to do (no step propagated since the last correction).
        Frozen (safe mode): predict only. A bad covariance re-initialises the filter (reset_event).
        """
        iv = self._iv
        n = iv.n_prop
        if n == 0:
            return False
        ukf = self.ukf
        T_s = n * self.dt_s
        if not self._healthy(ukf.x, ukf.P):
            self._covariance_reset()
            return True
        self._pred.dE = iv.sum_dE / n
        self._pred.beta = iv.sum_beta / n
        self._pred.centre = self._coarse(ukf.x.tolist(), T_s)
        self._pred.fine = list(self.xf)
        ukf.Q = self._process_noise(T_s)
        prior = list(self.xf)
        try:
            ukf.predict(dt=T_s)
            if iv.n_res > 0 and not self.frozen:
                with_theta = iv.n_theta > 0
                z = measurement(prior, with_theta, self.noise.delay_h, self.noise.delay_theta)
                r = iv.res
                nr = iv.n_res
                R = [self.noise.R_var[0] / nr, self.noise.R_var[1] / nr, self.noise.R_var[2] / nr]
                for i in range(3):
                    z[i] += r[i] / nr
                if with_theta:
                    z[3] += r[3] / iv.n_theta
                    R.append(self.noise.R_var[3] / iv.n_theta)
                ukf.update(np.array(z), R=np.diag(R), hx=self._hx_theta if with_theta else self._hx)
            ukf.P = 0.5 * (ukf.P + ukf.P.T)
            ok = self._healthy(ukf.x, ukf.P)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError, OverflowError):
            ok = False
        self._clear_interval()
        self.health.corrections += 1
        self.health.last_correct_tick = tick
        if not ok:
            self._covariance_reset()
            return True
        self._apply(ukf.x.tolist(), blend=self.blend_steps > 0)
        return True

    # -- diagnostics ---------------------------------------------------------------------------
    def sigma(self, index: int) -> float:
        """1 sigma of state `index` (ukf_model.IX_*) after the last correction."""
        v = float(self.ukf.P[index, index])
        return math.sqrt(v) if v >= 0 else math.nan

    # -- internals -----------------------------------------------------------------------------
    def _remember(self, s: SensorSample) -> None:
        good = self.good
        g = good.values
        g[0], g[1], g[2] = s.V_fps, s.h_ft, s.q_radps
        good.theta = bool(s.valid & VALID_THETA)
        g[3] = s.theta_rad if good.theta else 0.0
        good.have = True

    def _propagate(self, dE: float, throttle: float, dt: float) -> None:
        x = self.xf
        if not x[IX_V] > 1.0:      # the model divides by V; also catches NaN: start again from measurements
            self._covariance_reset()
        beta = self.engine.beta
        d = self._d = derivative(x, dE, om.thrust_lbf(x[IX_V], beta), self.noise.inv_tau)
        for i in range(N_X):
            x[i] += dt * d[i]
        self.engine.step(throttle, dt)
        self._iv.add_step(dE, beta)
        self._last_dE, self._last_thr = dE, throttle
        self._blend.advance()

    def _catch_up(self, step: int, dt: float) -> None:
        """Propagate over samples the estimator never saw (e.g. rejected upstream), commands held."""
        if self._next_step is None:
            self._next_step = step
            return
        gap = step - self._next_step
        if gap == 0:
            return
        if 0 < gap <= MAX_CATCH_UP_STEPS:
            for _ in range(gap):
                if self.auto_correct and self._iv.n_prop >= self.period_steps:
                    self.correct(self._next_step)
                self._propagate(self._last_dE, self._last_thr, dt)
                self._next_step += 1
            self.health.skipped_steps += gap
        else:
            self.health.step_discontinuities += 1

    def _coarse(self, x: list, T_s: float) -> list:
        substeps = max(1, int(math.ceil(T_s / 0.02 - 1e-9)))
        return propagate_heun(x, self._pred.dE, self._pred.beta, T_s, substeps, self.noise.inv_tau)

    def _fx(self, s: np.ndarray, dt: float) -> np.ndarray:
        y = self._coarse(s.tolist(), dt)
        c, f = self._pred.centre, self._pred.fine
        return np.array([f[i] + (y[i] - c[i]) for i in range(N_X)])

    def _hx(self, x: np.ndarray) -> np.ndarray:
        return np.array(measurement(x, False, self.noise.delay_h, self.noise.delay_theta))

    def _hx_theta(self, x: np.ndarray) -> np.ndarray:
        return np.array(measurement(x, True, self.noise.delay_h, self.noise.delay_theta))

    def _process_noise(self, T_s: float) -> np.ndarray:
        return np.diag(process_noise_diag(T_s, self.noise.proc_var, self.noise.bias_var, self.noise.tau))

    @staticmethod
    def _healthy(x: np.ndarray, P: np.ndarray) -> bool:
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
            return False
        try:
            np.linalg.cholesky(P)
        except np.linalg.LinAlgError:
            return False
        return True

    def _clear_interval(self) -> None:
        self._iv.clear()

    def _initial_mean(self) -> list:
        good = self.good
        g = good.values
        gamma0 = 0.0
        if good.have:
            V, h, q = g[0], g[1], g[2]
        else:  # no good sample yet: keep V, h, q of the present mean
            V, h, q = self.xf[IX_V], self.xf[IX_H], self.xf[IX_Q]
        alpha0 = g[3] - gamma0 if good.theta else self.cfg.trim.alpha_rad
        return [V, h, gamma0, alpha0, q, 0.0, 0.0, 0.0, 0.0, 0.0]

    def _init_state(self, blend: bool) -> None:
        x = self._initial_mean()
        self.ukf.x = np.array(x)
        self.ukf.P = self.P0.copy()
        self._clear_interval()
        self._apply(x, blend)

    def _apply(self, x_new: list, blend: bool) -> None:
        """Make x_new the filter's mean; with `blend`, the output reaches it linearly over blend_steps."""
        x = self.xf
        if blend and all(math.isfinite(v) for v in x):
            self._blend.add(x, x_new)
        else:
            self._blend.clear()
        for i in range(N_X):
            x[i] = x_new[i]

    def _covariance_reset(self) -> None:
        self.health.covariance_resets += 1
        self.health.reset_event = True
        self._init_state(blend=self.blend_steps > 0)
