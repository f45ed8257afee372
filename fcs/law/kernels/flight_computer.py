"""The compiled flight computer: the reference's interface, each control cycle one numba call.

`CompiledFlightComputer(cfg, schedule)` has the public interface of fcs.law.flight_computer.FlightComputer
(step, state / set_state, safe mode, estimator_task, the counters, signals by name, est, cmd, the
networks' weight norms through `dsc.networks()` / `estimator.networks()`) and `signal_array`, the
cycle's signals as one float64 array (fcs.law.signals.SIGNAL_NAMES order, updated in place).

How. It keeps a reference FlightComputer of the same configuration as its twin (fcs.law.kernels.sync):
the parameters come from it, and every rare path runs on it with the buffer's state copied in and
back (checkpoints, the cross-channel state, entering and leaving safe mode, the first cycle and the
first after a warm restart (RC_SLOW)). So state() gives the reference's dict (a checkpoint restores in
either kernel mode) and those paths are the reference's. The UKF's 50 Hz correction is compiled too (fcs.law.kernels.ukf_correct: filterpy's
predict and update transcribed, on the buffer and the twin's filterpy x and P). `step` passes the
sample's fields to fcs.law.kernels.cycle.cycle and copies the command out: a few hundred ns of Python
around the call.
"""
from __future__ import annotations

from fcs.law.control.commands import CommandSchedule
from fcs.law.flight_computer import FlightComputer
from fcs.law.kernels.kset import LAW, modules_for
from fcs.law.kernels.layout import N_SIGNALS, OFF, RC_OK, RC_SLOW, RC_UKF_RESET, SIGNALS
from fcs.law.kernels.params import build_buffer
from fcs.law.kernels.sync import Twin
from fcs.law.kernels.views import BufferFields, DSCView, EstimatorView, counter
from fcs.law.records import ActuatorCommand, SensorSample
from fcs.law.signals import SignalView

_E, _T = OFF["cmd.elevator_rad"], OFF["cmd.throttle"]


class CompiledFlightComputer:
    kernels = "compiled"

    def __init__(self, cfg, schedule: CommandSchedule) -> None:
        LAW.warm_up(modules_for(cfg))
        from fcs.law.kernels.cycle import cycle
        ref = FlightComputer(cfg, schedule)
        self._ref = ref
        self.cfg, self.schedule, self.dt_s = cfg, schedule, cfg.dt_s
        b, banks = build_buffer(ref)
        self._b, self._banks = b, banks
        self._twin = Twin(ref, b, banks)
        self._twin.push()
        self._mv = memoryview(b)
        self._cycle = cycle
        self.cmd: ActuatorCommand = ref.cmd
        self.signal_array = b[SIGNALS:SIGNALS + N_SIGNALS]
        self.signals = SignalView(self.signal_array)
        self.est = BufferFields(b, "est")
        self.pi, self.h_filter, self.V_filter = BufferFields(b, "pi"), BufferFields(b, "h_filter"), BufferFields(b, "V_filter")
        self.limiter = BufferFields(b, "limiter") if ref.limiter is not None else None
        self.dsc = DSCView(ref.dsc, b, banks["dsc.bank"])
        self.estimator = EstimatorView(self, ref.estimator, b, banks.get("estimator.obs.bank"))

    # -- the cycle ---------------------------------------------------------------------------------
    def step(self, s: SensorSample, tick: int) -> ActuatorCommand:
        """One control cycle (FlightComputer.step), one compiled call; returns the (reused) command."""
        cmd = self.cmd
        cmd.step, cmd.t_us, cmd.stamp_ns = tick, s.t_us, s.stamp_ns
        rc = self._cycle(self._b, tick, s.step, s.V_fps, s.h_ft, s.gamma_rad, s.alpha_rad, s.q_radps, s.theta_rad,
                         s.elevator_applied_rad, s.throttle_applied, s.valid)
        if rc == RC_OK:
            mv = self._mv
            cmd.elevator_rad = mv[_E]
            cmd.throttle = mv[_T]
        elif rc == RC_SLOW:
            self._twin.call(lambda r: r.step(s, tick))
        elif rc == RC_UKF_RESET:
            mv = self._mv
            cmd.elevator_rad = mv[_E]
            cmd.throttle = mv[_T]
            self.estimator.reset_filter()
        return cmd                                   # RC_HOLD: the last command holds

    # -- what runs on the reference twin -------------------------------------------------------------
    def _on_twin(self, fn, groups=None):
        return self._twin.call(fn, groups)

    def set_adaptation_frozen(self, frozen: bool) -> None:
        self._on_twin(lambda r: r.set_adaptation_frozen(frozen))

    def enter_safe_mode(self) -> None:
        self._on_twin(lambda r: r.enter_safe_mode())

    def leave_safe_mode(self, s: SensorSample) -> None:
        self._on_twin(lambda r: r.leave_safe_mode(s))

    def begin_transfer(self, s: SensorSample) -> None:
        self._on_twin(lambda r: r.begin_transfer(s))

    def estimator_task(self, tick: int, now_ns: int = 0) -> None:
        """The estimator's slow task (the UKF's correction, compiled), as the reference's."""
        est = self.estimator
        if est.correction_due:
            est.correct(tick)

    def state(self) -> dict:
        """FlightComputer.state() of this state (off the hot path: it allocates)."""
        self._twin.pull()
        return self._ref.state()

    def set_state(self, d: dict, warm_restart: bool = True) -> None:
        """FlightComputer.set_state (a checkpoint of either kernel mode)."""
        self._on_twin(lambda r: r.set_state(d, warm_restart))

    # -- counters and flags (read from the buffer) -----------------------------------------------------
    cycles = counter("cycles")
    stale_cycles = counter("stale_cycles")        # run on a sample already used (its successor late)
    late_samples = counter("late_samples")        # fresh samples used one or more cycles after their own
    input_rejects = counter("input_rejects", 3)   # by fcs.law.input_check reason
    safe_mode = counter("safe_mode", cast=bool)

