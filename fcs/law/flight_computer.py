"""The flight computer's control cycle: estimator, guidance, PI airspeed and DSC altitude control.

`FlightComputer.step(sample, tick)` is one 1 kHz cycle and a pure step function of (state,
measurement, time step): the mission time is tick * dt_s (injected), no clock is read, nothing is
printed, logged or allocated. Order within a cycle (zero-order hold on the commands):
  1. input check of a new sample (non-finite / out-of-range / missing channel -> rejected and
     counted, the last command is held, nothing is fed to the estimator or controllers);
  2. the estimate for this cycle (truth or observer): the controllers use its h, V, q and
     gamma, alpha (measured values pass straight through for truth and the SMOs, the paper's
     assumption; the UKF gives filtered ones);
  3. filtered demands h_d, V_d (section VII) and the flight-path demand gamma_d, eq (24) (law
     "paper") or with the demand's rate fed forward (law "feedforward", fcs.law.control.flight_path);
  4. DSC elevator (30)-(50) (the paper's, or fcs.law.control.dsc_limited when the actuators have limits)
     and PI throttle; with known actuator limits the elevator is faded in from trim at start-up and
     kept within the position and rate limits (fcs.law.control.limited_filter.ElevatorLimiter);
  5. every block advances to the next cycle (the DSC told the elevator actually sent).
Every block has one shape (fcs.law.control, as the estimators): `sync(n)` over the n cycles missed,
`output(...)` for this cycle (nothing advances), `advance(...)` once the commands are known.
Time base. The cycle's time is `tick`, the sample's is `sample.step`. The step may be called on every
tick with the newest sample there is: a sample already used (its successor has not arrived) or one
that arrives a cycle late is fine. The cycles elapsed since the last one (n, up to MAX_CATCH_UP; after
a longer gap the blocks resume) advance the command filters, the PI, the DSC filters and networks,
and the estimator (fcs.law.estimation.estimator: `sync`, `lag`, `fresh`); the age of the sample (tick -
sample.step) is compensated in the estimator. A loop with every sample on time (tick == sample.step,
one tick apart) runs exactly the paper's per-sample arithmetic.
"""
from __future__ import annotations

import numpy as np

from fcs.law.config import FcsConfig
from fcs.law.control.command_filter import ThirdOrderFilter
from fcs.law.control.commands import CommandSchedule
from fcs.law.control.dsc import DSCController
from fcs.law.control.dsc_limited import LimitAwareDSC
from fcs.law.control.flight_path import flight_path_demand, flight_path_demand_feedforward
from fcs.law.control.limited_filter import ElevatorLimiter
from fcs.law.control.pi_speed import PISpeedController
from fcs.law.estimation import onboard_model as om
from fcs.law.estimation.estimator import Estimate, make_estimator
from fcs.law.input_check import REASONS, check_sample
from fcs.law.records import MODE_NORMAL, MODE_SAFE, ActuatorCommand, SensorSample
from fcs.law.signals import SIGNAL_NAMES, FcsSignals

MAX_CATCH_UP = 100  # cycles: a longer gap (safe mode, 20 ms of sensor silence in the fcs process) resumes
CATCH_UP_SAFE_MODE = 20   # cycles: a safe-mode gap up to this is caught up (the observers' extrapolation
                          # holds that long), a longer one re-seeds

V_TRIM_FPS = 15060.0
G1_NOMINAL = 0.6203 * om.HALF_RHO_S * V_TRIM_FPS / om.M0_SLUG                             # g1 of (26) [1/s]
G3_NOMINAL = om.HALF_RHO_S * V_TRIM_FPS ** 2 * om.CBAR0_FT * om.CE0 / om.I0_SLUGFT2        # g3 of (26) [1/s^2]


class FlightComputer:
    def __init__(self, cfg: FcsConfig, schedule: CommandSchedule) -> None:
        self.cfg = cfg
        self.schedule = schedule
        self.dt_s = cfg.dt_s
        self.h_filter = ThirdOrderFilter(cfg.altitude_filter.gain, cfg.altitude_filter.pole_radps, cfg.dt_s)
        self.V_filter = ThirdOrderFilter(cfg.speed_filter.gain, cfg.speed_filter.pole_radps, cfg.dt_s)
        self.h_filter.reset(schedule.h0_ft)
        self.V_filter.reset(schedule.V0_fps)
        act = cfg.actuators
        self.pi = PISpeedController(cfg.pi, cfg.trim.throttle, act.throttle_min, act.throttle_max)
        if cfg.dsc_law == "limit-aware":
            self.dsc = LimitAwareDSC(cfg.dsc, cfg.dt_s, cfg.trim.elevator_rad, G1_NOMINAL, G3_NOMINAL)
        else:
            self.dsc = DSCController(cfg.dsc, cfg.dt_s, cfg.trim.elevator_rad)
        self._limit_aware = self.dsc.law == "limit-aware"
        self._feedforward = cfg.guidance.law == "feedforward"
        self.limiter = None if act.is_ideal else ElevatorLimiter(
            act.elevator_limit_rad, act.elevator_rate_limit_radps, cfg.dt_s, cfg.trim.elevator_rad)
        self._startup_steps = int(round(cfg.dsc.cf.startup_fade_s / cfg.dt_s)) if self._limit_aware else 0
        self._shaped = self.limiter is not None or self._limit_aware
        self._run_steps = 0
        self.estimator = make_estimator(cfg, 0.0, cfg.trim.alpha_rad)
        self.est = Estimate()
        self.cmd = ActuatorCommand()
        self.cmd.elevator_rad = cfg.trim.elevator_rad
        self.cmd.throttle = cfg.trim.throttle
        self.input_rejects = [0] * len(REASONS)  # by fcs.law.input_check reason
        self.cycles = 0
        self.stale_cycles = 0          # cycles run on a sample already used (its successor was late)
        self.late_samples = 0          # fresh samples used one or more cycles after their own
        self.safe_mode = False
        self._started = False
        self._reseed_next = False
        self._fade_w = 1.0  # >= 1: no transfer in progress
        self._last_tick = -1
        self._last_sample_step = -1
        self._last_rejected = False
        self._fade_from = (cfg.trim.elevator_rad, cfg.trim.throttle)
        self._h_cmd_ft, self._V_cmd_fps = schedule.h0_ft, schedule.V0_fps  # raw commands, held over a step
        self.signals = FcsSignals()  # the last cycle's signals, read by name (recorder, telemetry)
        self._signal_array = np.zeros(len(SIGNAL_NAMES))
        sig = self.signals
        sig.h_cmd_ft = sig.h_d_ft = schedule.h0_ft
        sig.V_cmd_fps = sig.V_d_fps = schedule.V0_fps
        sig.elevator_rad, sig.throttle = cfg.trim.elevator_rad, cfg.trim.throttle

    kernels = "reference"

    @property
    def signal_array(self) -> np.ndarray:
        """The last cycle's signals as one array (fcs.law.signals.SIGNAL_NAMES order), filled when read."""
        return self.signals.fill(self._signal_array)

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
        """Resume on a fresh sample. A gap of at most CATCH_UP_SAFE_MODE cycles is caught up like missed
        cycles (the time base: every block advances over it, so nothing is re-seeded and nothing jumps: a
        re-seed of a 5 ms gap left the law 5 ms behind the vehicle, and fig6's elevator kicked by 1.4
        deg). After a longer gap (the observers' extrapolation would not hold: fig6 diverged after 60 ms)
        the observer is re-seeded from the measurements and the DSC filters (38), (42) re-anchored with
        their lags (fcs.law.control.dsc: no kick), the blocks resume. Either way the commands fade in
        from the held ones by as much of the transfer time as the gap lasted (a gap of transfer_time_s
        or more: the whole fade; a 25 ms stall: 5 % of it), never from further back than a fade still in
        progress: repeated short stalls (a starved process) cannot keep the controller's authority near
        zero while the unstable short period grows."""
        self.safe_mode = False
        self.set_adaptation_frozen(False)
        gap = s.step - self._last_tick if self._last_tick >= 0 else MAX_CATCH_UP + 1
        short = 0 < gap <= CATCH_UP_SAFE_MODE
        if not short:
            self.estimator.reseed(s)
            self.dsc.restart_filters()
        w = self._fade_w
        self.begin_transfer(s)
        if self._last_tick >= 0:
            gap_s = gap * self.dt_s
            self._fade_w = min(w, max(0.0, 1.0 - gap_s / self.cfg.transfer_time_s))
        self.cmd.mode = MODE_NORMAL
        self.signals.safe_mode = 0.0
        if not short:
            self._last_tick = -1     # re-seeded at the sample's time: the blocks resume, nothing to catch up

    def begin_transfer(self, s: SensorSample) -> None:
        """Fade the commands in from what the vehicle applies now (bumpless transfer)."""
        self._fade_from = (s.elevator_applied_rad, s.throttle_applied)
        self._fade_w = 0.0
        if self.limiter is not None:
            self.limiter.last = s.elevator_applied_rad

    def estimator_task(self, tick: int, now_ns: int = 0) -> None:
        """The estimator's slow task, at estimator.correct_rate_hz, after the control step (the
        executive's task table schedules it)."""
        est = self.estimator
        if est.correction_due:
            est.correct(tick)

    # -- warm restart --------------------------------------------------------------------------
    def state(self) -> dict:
        """Everything adaptive or dynamic, for a checkpoint or the cross-channel link of a standby
        (off the hot path: it allocates). `cycle` is the cycle's own bookkeeping (last tick, the
        raw commands held over a step, the bumpless-transfer fade)."""
        d = {"h_filter": self.h_filter.state(), "V_filter": self.V_filter.state(), "pi": self.pi.state(),
             "dsc": self.dsc.state(), "estimator": self.estimator.state(),
             "cmd": {"elevator_rad": self.cmd.elevator_rad, "throttle": self.cmd.throttle},
             "cycle": {"last_tick": float(self._last_tick), "h_cmd_ft": self._h_cmd_ft,
                       "V_cmd_fps": self._V_cmd_fps, "fade_w": self._fade_w,
                       "fade_elevator_rad": self._fade_from[0], "fade_throttle": self._fade_from[1],
                       "last_sample_step": float(self._last_sample_step), "run_steps": float(self._run_steps),
                       "limiter_last_rad": self.limiter.last if self.limiter is not None else 0.0}}
        return d

    def set_state(self, d: dict, warm_restart: bool = True) -> None:
        """Restore `state()`.

        warm_restart (a checkpoint of a process that died): the DSC filters re-initialise and the
        estimator is re-seeded from the first sample that follows, and the commands fade in from
        what the vehicle applies. Otherwise (a standby taking the active lane's state over the
        cross-channel link) everything continues exactly where the other lane is: on the same
        samples, the two then compute the same commands.
        """
        self.h_filter.set_state(d["h_filter"])
        self.V_filter.set_state(d["V_filter"])
        self.pi.set_state(d["pi"])
        self.dsc.set_state(d["dsc"], restart_filters=warm_restart)
        self.estimator.set_state(d.get("estimator", {}))  # {} for the full-state estimator
        self.cmd.elevator_rad = float(d["cmd"]["elevator_rad"])
        self.cmd.throttle = float(d["cmd"]["throttle"])
        self._started = True
        self._reseed_next = warm_restart
        self._run_steps = self._startup_steps    # a warm restart fades from the applied position instead
        cyc = d.get("cycle")
        if cyc is not None and not warm_restart:
            self._last_sample_step = int(cyc.get("last_sample_step", -1))
            self._run_steps = int(cyc.get("run_steps", self._startup_steps))
            if self.limiter is not None:
                self.limiter.last = float(cyc.get("limiter_last_rad", self.limiter.last))
            self._last_tick = int(cyc["last_tick"])
            self._h_cmd_ft, self._V_cmd_fps = float(cyc["h_cmd_ft"]), float(cyc["V_cmd_fps"])
            self._fade_w = float(cyc["fade_w"])
            self._fade_from = (float(cyc["fade_elevator_rad"]), float(cyc["fade_throttle"]))

    # -- the cycle -------------------------------------------------------------------------------
    def step(self, s: SensorSample, tick: int) -> ActuatorCommand:
        """One control cycle at mission time tick * dt with the newest sample `s`; returns the (reused)
        command. `s` may be older than the cycle (s.step < tick) and may have been used before."""
        cmd = self.cmd
        # the command is for this cycle; t_us and stamp_ns echo the sample it was computed from
        cmd.step, cmd.t_us, cmd.stamp_ns = tick, s.t_us, s.stamp_ns
        fresh = s.step != self._last_sample_step
        if not self._accept(s, fresh):
            return cmd  # hold the last command
        self.cycles += 1
        dt = self.dt_s
        n_elapsed, lag = self._elapsed(s, tick, fresh)
        t = tick * dt
        hf, Vf = self.h_filter, self.V_filter
        est = self.est
        estimator = self.estimator
        dsc, pi = self.dsc, self.pi
        if n_elapsed > 1:             # the missed cycles, with the raw commands held
            n_missed = n_elapsed - 1
            hf.sync(n_missed, self._h_cmd_ft)
            Vf.sync(n_missed, self._V_cmd_fps)
            dsc.sync(n_missed)
            estimator.sync(n_missed, dt)
        estimator.output(s, est, lag)
        hf_y, Vf_y = hf.y, Vf.y
        k_hf = self.cfg.guidance.k_hf_per_s
        if self._feedforward:
            gd, gd_dot = flight_path_demand_feedforward(est.h_ft, hf_y, est.V_fps, est.gamma_rad, hf.y_dot,
                                                        hf.y_ddot, k_hf)
        else:
            gd, gd_dot = flight_path_demand(est.h_ft, hf_y, est.V_fps, est.gamma_rad, hf.y_dot, k_hf)  # (24)
        dE = dsc.output(est.gamma_rad, est.theta_rad, est.q_radps, est.V_fps, gd, gd_dot)
        beta_c = pi.output(Vf_y, est.V_fps)
        adapt = self._run_steps >= self._startup_steps   # no adaptation during the start-up fade
        if self._shaped or self._fade_w < 1.0:
            dE, beta_c = self._shape(dE, beta_c, n_elapsed)
        dsc.advance(dE, adapt)
        pi.advance(dt * n_elapsed)
        estimator.advance(s, dE, beta_c, dt, lag, fresh)
        h_cmd = self._h_cmd_ft = self.schedule.h_cmd_ft(t)
        V_cmd = self._V_cmd_fps = self.schedule.V_cmd_fps(t)
        hf.advance(h_cmd)
        Vf.advance(V_cmd)
        cmd.elevator_rad = dE
        cmd.throttle = beta_c
        self._publish(t, h_cmd, V_cmd, hf_y, Vf_y, gd, gd_dot, dE, beta_c, s.elevator_applied_rad)
        sig = self.signals
        sig.sample_step, sig.cycles_elapsed = s.step, n_elapsed
        return cmd

    def _accept(self, s: SensorSample, fresh: bool) -> bool:
        """Input check of a fresh sample (a rejected one is counted and the command held, also while
        it is the newest there is); start or re-seed the estimator on the first usable one."""
        if fresh:
            self._last_sample_step = s.step
            reason = self._check(s)
            self._last_rejected = reason >= 0
            if reason >= 0:
                self.input_rejects[reason] += 1
                return False
        elif self._last_rejected:
            return False    # the same rejected sample again: still holding
        if not self._started:
            self.estimator.reset(s)
            self._started = True
        elif self._reseed_next:
            self.estimator.reseed(s)
            self.begin_transfer(s)
            self._reseed_next = False
            self._last_tick = -1
        return True

    def _elapsed(self, s: SensorSample, tick: int, fresh: bool) -> tuple[int, int]:
        """(cycles since the last one, cycles the sample is older than this one). n > 1 after a missed
        cycle or a rejected sample: for gaps up to MAX_CATCH_UP every block catches up, so all keep the
        vehicle's time base; after a longer gap (safe mode) they just resume (n = 1)."""
        n_elapsed = tick - self._last_tick if 0 <= self._last_tick < tick else 1
        if n_elapsed > MAX_CATCH_UP:
            n_elapsed = 1
        self._last_tick = tick
        lag = tick - s.step
        if lag or not fresh:
            if lag < 0 or lag > MAX_CATCH_UP:
                lag = 0
            if not fresh:
                self.stale_cycles += 1
            elif lag:
                self.late_samples += 1
        return n_elapsed, lag

    def _shape(self, dE: float, beta_c: float, n_elapsed: int) -> tuple[float, float]:
        """The start-up fade from trim (limit-aware law, adaptation held), the bumpless transfer after
        safe mode or a warm restart, and the known elevator limits."""
        if self._run_steps < self._startup_steps:  # start-up: from the trim elevator to the law's
            self._run_steps += n_elapsed
            w = min(1.0, self._run_steps / self._startup_steps)
            dE = self.cfg.trim.elevator_rad + w * (dE - self.cfg.trim.elevator_rad)
        if self._fade_w < 1.0:  # bumpless transfer after safe mode or a warm restart
            w = self._fade_w = min(1.0, self._fade_w + self.dt_s * n_elapsed / self.cfg.transfer_time_s)
            e0, t0 = self._fade_from
            dE = e0 + w * (dE - e0)
            beta_c = t0 + w * (beta_c - t0)
        limiter = self.limiter
        if limiter is not None:
            dE = limiter.output(dE, n_elapsed)
            limiter.advance(dE)
        return dE, beta_c

    def _publish(self, t, h_cmd, V_cmd, h_d, V_d, gd, gd_dot, dE, beta_c, dE_applied) -> None:
        """The cycle's signals into the record (plain stores, nothing allocated)."""
        sig, est, dsc = self.signals, self.est, self.dsc
        sig.t_s = t
        sig.h_cmd_ft, sig.V_cmd_fps, sig.h_d_ft, sig.V_d_fps = h_cmd, V_cmd, h_d, V_d
        sig.gamma_d_rad, sig.gamma_d_dot_radps = gd, gd_dot
        sig.gamma_est_rad, sig.alpha_est_rad, sig.theta_est_rad = est.gamma_rad, est.alpha_rad, est.theta_rad
        sig.q_est_radps, sig.h_est_ft, sig.V_est_fps = est.q_radps, est.h_ft, est.V_fps
        sig.h_hat_ft, sig.q_hat_radps = est.h_hat_ft, est.q_hat_radps
        sig.S1, sig.S2, sig.S3, sig.z2, sig.z3 = dsc.S1, dsc.S2, dsc.S3, dsc.z2, dsc.z3
        sig.elevator_rad, sig.throttle, sig.elevator_applied_rad = dE, beta_c, dE_applied


def make_flight_computer(cfg: FcsConfig, schedule: CommandSchedule):
    """The flight computer `cfg.kernels` asks for: this reference, or its compiled twin
    (fcs.law.kernels.flight_computer.CompiledFlightComputer: the same interface, one numba call a cycle)."""
    if cfg.kernels == "reference":
        return FlightComputer(cfg, schedule)
    from fcs.law.kernels.flight_computer import CompiledFlightComputer  # numba and the kernels: only compiled
    return CompiledFlightComputer(cfg, schedule)
