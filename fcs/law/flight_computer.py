"""The flight computer's control cycle: estimator, guidance, PI airspeed and DSC altitude control.

`FlightComputer.step(sample, tick)` is one 1 kHz cycle and a pure step function of (state,
measurement, time step): the mission time is tick * dt_s (injected), no clock is read, nothing is
printed, logged or allocated. Order within a cycle (zero-order hold on the commands):
  1. input check of the sample (non-finite / out-of-range / missing channel -> rejected and
     counted, the last command is held, nothing is fed to the estimator or controllers);
  2. the estimate for this sample (truth or observer): the controllers use its h, V, q and
     gamma, alpha (measured values pass straight through for truth and the SMOs, the paper's
     assumption; the UKF gives filtered ones);
  3. filtered demands h_d, V_d (section VII) and the flight-path demand gamma_d, eq (24);
  4. DSC elevator (30)-(50) and PI throttle;
  5. the estimator and command filters advance to the next sample.
"""
from __future__ import annotations

from fcs.law.config import FcsConfig
from fcs.law.control.command_filter import ThirdOrderFilter
from fcs.law.control.commands import CommandSchedule
from fcs.law.control.dsc import DSCController
from fcs.law.control.flight_path import flight_path_demand
from fcs.law.control.pi_speed import PISpeedController
from fcs.law.estimation.estimator import Estimate, make_estimator
from fcs.law.input_check import REASONS, check_sample
from fcs.law.records import MODE_NORMAL, MODE_SAFE, ActuatorCommand, SensorSample
from fcs.law.signals import FcsSignals

MAX_CATCH_UP = 20  # steps


class FlightComputer:
    def __init__(self, cfg: FcsConfig, schedule: CommandSchedule) -> None:
        self.cfg = cfg
        self.schedule = schedule
        self.dt_s = cfg.dt_s
        self.h_filter = ThirdOrderFilter(cfg.altitude_filter.gain, cfg.altitude_filter.pole_radps, cfg.dt_s)
        self.V_filter = ThirdOrderFilter(cfg.speed_filter.gain, cfg.speed_filter.pole_radps, cfg.dt_s)
        self.h_filter.reset(schedule.h0_ft)
        self.V_filter.reset(schedule.V0_fps)
        self.pi = PISpeedController(cfg.pi, cfg.trim.throttle)
        self.dsc = DSCController(cfg.dsc, cfg.dt_s, cfg.trim.elevator_rad)
        self.estimator = make_estimator(cfg, 0.0, cfg.trim.alpha_rad)
        self.est = Estimate()
        self.cmd = ActuatorCommand()
        self.cmd.elevator_rad = cfg.trim.elevator_rad
        self.cmd.throttle = cfg.trim.throttle
        self.input_rejects = [0] * len(REASONS)  # by fcs.law.input_check reason
        self.cycles = 0
        self.safe_mode = False
        self._started = False
        self._reseed_next = False
        self._fade_w = 1.0  # >= 1: no transfer in progress
        self._last_tick = -1
        self._fade_from = (cfg.trim.elevator_rad, cfg.trim.throttle)
        self._h_cmd_ft, self._V_cmd_fps = schedule.h0_ft, schedule.V0_fps  # raw commands, held over a step
        self.signals = FcsSignals()  # the last cycle's signals, read by name (recorder, telemetry)
        sig = self.signals
        sig.h_cmd_ft = sig.h_d_ft = schedule.h0_ft
        sig.V_cmd_fps = sig.V_d_fps = schedule.V0_fps
        sig.elevator_rad, sig.throttle = cfg.trim.elevator_rad, cfg.trim.throttle

    # -- input check ---------------------------------------------------------------------------
    def _check(self, s: SensorSample) -> int:
        """-1 if the sample is usable, else a reason of fcs.law.input_check."""
        return check_sample(s, self.estimator.required_valid)

    # -- safe mode (sensor loss) ---------------------------------------------------------------
    def set_adaptation_frozen(self, frozen: bool) -> None:
        """Freeze NN adaptation, the PI integrator and observer adaptation (safe mode)."""
        self.dsc.frozen = frozen
        self.pi.frozen = frozen
        self.estimator.frozen = frozen

    def enter_safe_mode(self) -> None:
        self.safe_mode = True
        self.set_adaptation_frozen(True)
        self.cmd.mode = MODE_SAFE
        self.signals.safe_mode = 1.0

    def leave_safe_mode(self, s: SensorSample) -> None:
        """Re-seed from the measurements and resume: the observer, and the DSC filters (38), (42) (they
        did not run while no sample came: as after a warm restart); commands fade in from the held ones,
        by as much of the transfer time as the gap lasted (a gap of transfer_time_s or more: the whole
        fade; a 25 ms stall: 5 % of it), never from further back than a fade still in progress. So
        repeated short stalls (a starved process) cannot keep the controller's authority near zero
        while the unstable short period grows."""
        self.safe_mode = False
        self.set_adaptation_frozen(False)
        self.estimator.reseed(s)
        self.dsc.restart_filters()
        w = self._fade_w
        self.begin_transfer(s)
        if self._last_tick >= 0:
            gap_s = (s.step - self._last_tick) * self.dt_s
            self._fade_w = min(w, max(0.0, 1.0 - gap_s / self.cfg.transfer_time_s))
        self.cmd.mode = MODE_NORMAL
        self.signals.safe_mode = 0.0

    def begin_transfer(self, s: SensorSample) -> None:
        """Fade the commands in from what the vehicle applies now (bumpless transfer)."""
        self._fade_from = (s.elevator_applied_rad, s.throttle_applied)
        self._fade_w = 0.0

    def estimator_task(self, tick: int, now_ns: int = 0) -> None:
        """The estimator's slow task, at estimator.correct_rate_hz, after the control step (the
        executive's task table schedules it)."""
        est = self.estimator
        if est.correction_due:
            est.correct(tick)

    # -- warm restart --------------------------------------------------------------------------
    def state(self) -> dict:
        """Everything adaptive or dynamic, for a checkpoint (off the hot path: it allocates)."""
        d = {"h_filter": self.h_filter.state(), "V_filter": self.V_filter.state(), "pi": self.pi.state(),
             "dsc": self.dsc.state(), "estimator": self.estimator.state(),
             "cmd": {"elevator_rad": self.cmd.elevator_rad, "throttle": self.cmd.throttle}}
        return d

    def set_state(self, d: dict) -> None:
        """Restore a checkpoint; the estimator is re-seeded from the first sample that follows."""
        self.h_filter.set_state(d["h_filter"])
        self.V_filter.set_state(d["V_filter"])
        self.pi.set_state(d["pi"])
        self.dsc.set_state(d["dsc"])
        self.estimator.set_state(d.get("estimator", {}))  # {} for the full-state estimator
        self.cmd.elevator_rad = float(d["cmd"]["elevator_rad"])
        self.cmd.throttle = float(d["cmd"]["throttle"])
        self._started = True
        self._reseed_next = True

    # -- the cycle -------------------------------------------------------------------------------
    def step(self, s: SensorSample, tick: int) -> ActuatorCommand:
        """One control cycle for sample `s` at mission time tick * dt; returns the (reused) command."""
        cmd = self.cmd
        cmd.step, cmd.t_us, cmd.stamp_ns = s.step, s.t_us, s.stamp_ns
        reason = self._check(s)
        if reason >= 0:
            self.input_rejects[reason] += 1
            return cmd  # hold the last command
        if not self._started:
            self.estimator.reset(s)
            self._started = True
        elif self._reseed_next:
            self.estimator.reseed(s)
            self.begin_transfer(s)
            self._reseed_next = False
        self.cycles += 1
        dt = self.dt_s
        # Steps since the last cycle: > 1 after a lost or late sample in real time. For short gaps
        # (up to MAX_CATCH_UP steps) the command filters and the PI integrator catch up, so the
        # reference keeps the vehicle's time base; after a longer gap (safe mode) they just resume.
        n_elapsed = tick - self._last_tick if 0 <= self._last_tick < tick else 1
        if n_elapsed > MAX_CATCH_UP:
            n_elapsed = 1
        self._last_tick = tick
        t = tick * dt
        hf, Vf = self.h_filter, self.V_filter
        for _ in range(n_elapsed - 1):  # the missed steps, with the raw commands held
            hf.advance(self._h_cmd_ft)
            Vf.advance(self._V_cmd_fps)
        est = self.est
        self.estimator.output(s, est)
        hf_y, Vf_y = hf.y, Vf.y
        gd, gd_dot = flight_path_demand(est.h_ft, hf_y, est.V_fps, est.gamma_rad, hf.y_dot,
                                        self.cfg.guidance.k_hf_per_s)                  # (24)
        dE = self.dsc.step(est.gamma_rad, est.theta_rad, est.q_radps, est.V_fps, gd, gd_dot)
        beta_c = self.pi.step(Vf_y, est.V_fps, dt * n_elapsed)
        if self._fade_w < 1.0:  # bumpless transfer after safe mode or a warm restart
            w = self._fade_w = min(1.0, self._fade_w + dt / self.cfg.transfer_time_s)
            e0, t0 = self._fade_from
            dE = e0 + w * (dE - e0)
            beta_c = t0 + w * (beta_c - t0)
        self.estimator.advance(s, dE, beta_c, dt)
        h_cmd = self._h_cmd_ft = self.schedule.h_cmd_ft(t)
        V_cmd = self._V_cmd_fps = self.schedule.V_cmd_fps(t)
        hf.advance(h_cmd)
        Vf.advance(V_cmd)
        cmd.elevator_rad = dE
        cmd.throttle = beta_c
        self._publish(t, h_cmd, V_cmd, hf_y, Vf_y, gd, gd_dot, dE, beta_c)
        return cmd

    def _publish(self, t, h_cmd, V_cmd, h_d, V_d, gd, gd_dot, dE, beta_c) -> None:
        """The cycle's signals into the record (plain stores, nothing allocated)."""
        sig, est, dsc = self.signals, self.est, self.dsc
        sig.t_s = t
        sig.h_cmd_ft, sig.V_cmd_fps, sig.h_d_ft, sig.V_d_fps = h_cmd, V_cmd, h_d, V_d
        sig.gamma_d_rad, sig.gamma_d_dot_radps = gd, gd_dot
        sig.gamma_est_rad, sig.alpha_est_rad, sig.theta_est_rad = est.gamma_rad, est.alpha_rad, est.theta_rad
        sig.q_est_radps, sig.h_est_ft, sig.V_est_fps = est.q_radps, est.h_ft, est.V_fps
        sig.h_hat_ft, sig.q_hat_radps = est.h_hat_ft, est.q_hat_radps
        sig.S1, sig.S2, sig.S3, sig.z2, sig.z3 = dsc.S1, dsc.S2, dsc.S3, dsc.z2, dsc.z3
        sig.elevator_rad, sig.throttle = dE, beta_c
