"""The flight-computer process: the control cycle on the executive, behind the MAVLink edge.

Task table (checked at start-up by fcs.executive.schedule):
  control       1 kHz  read the newest sensor sample, estimator + guidance + PI + DSC, send command
  link          10 Hz  link-health bookkeeping (rates, rejects)
  housekeeping  1 Hz   HEARTBEAT, TIMESYNC, HSV_LINK_STATUS, executive events -> log, gc
Lockstep: one cycle per received sample (tick = sample step; the clock is the sample time, as in
PX4's lockstep); a duplicate of the last sample (the plant resent it) is answered with the same
command, re-signed. Real time: the executive's ticker on CLOCK_MONOTONIC, phase-locked to the
plant's sample stamps; no valid sample for `sensor_timeout_ms` -> safe mode (hold the last
commands, adaptation and integrators frozen); on recovery the observer is re-seeded from the
measurements and control resumes from the held state.
"""
from __future__ import annotations

import time

from fcs.checkpoint import CheckpointWriter
from fcs.executive.clock import MonotonicClock, monotonic_ns
from fcs.executive.events import EV_SLIP as EXEC_SLIP
from fcs.executive.events import EV_TASK_OVERRUN as EXEC_TASK_OVERRUN
from fcs.executive.executive import Executive
from fcs.executive.histogram import LatencyHistogram
from fcs.executive.realtime import collect_since_freeze
from fcs.executive.schedule import TaskSpec
from fcs.executive.ticker import Ticker
from fcs.flight_computer import FlightComputer
from fcs.io_types import PLANT_END_OF_RUN, SensorSample
from fcs.link import reasons as R
from fcs.link.codec import fcs_codec
from fcs.link.endpoint import UdpEndpoint
from fcs.link.standard import (CUSTOM_MODE_NORMAL, CUSTOM_MODE_SAFE, TimesyncStats, heartbeat, timesync_reply,
                               timesync_request)
from fcs.process.fcs_telemetry import (EV_ESTIMATOR_RESET, EV_SAFE_MODE_OFF, EV_SAFE_MODE_ON, EV_SLIP,
                                       EV_TASK_OVERRUN)
from fcs.recorder import FcsRecorder



class PlantSilent(RuntimeError):
    """No sensor sample from the plant for longer than the idle timeout."""


class FcsApp:
    def __init__(self, mission, opts, key: bytes, log, stop, telemetry_factory=None) -> None:
        self.m = mission
        self.opts = opts
        self.log = log
        self.stop = stop
        self.fc = FlightComputer(mission.fcs, mission.schedule)
        self.rec = FcsRecorder(mission.n_steps)
        self.enc, self.rx = fcs_codec(key)
        self.d = self.rx.dialect
        self.ep = UdpEndpoint(opts.port, peer=("127.0.0.1", opts.plant_port), lock_peer=True,
                              rx_timestamps=opts.mode == "realtime")
        # real time: when each sample arrives relative to the plant's grid [ns] (kernel stamps)
        self.arrival = LatencyHistogram(n_bins=3000, bin_ns=1000)
        self.sample = SensorSample()
        self.rate_hz = int(round(1.0 / mission.dt_s))
        self.period_ns = int(round(mission.dt_s * 1e9))
        self.phase_ns = int(opts.phase_us * 1000)
        self.grid_ns = 0
        self.phase_relocks = 0
        self.tlm = telemetry_factory(self) if telemetry_factory is not None else None
        self.tasks = [
            TaskSpec("control", self.rate_hz, 0, opts.control_budget_us),
            TaskSpec("link", 10, 3 % max(1, self.rate_hz // 10), 200.0),
            TaskSpec("housekeeping", 1, 7 % self.rate_hz, 600.0),
            TaskSpec("checkpoint", 1, (self.rate_hz // 2) % self.rate_hz, 600.0),
        ]
        callbacks = {"control": self._control, "link": self._link, "housekeeping": self._housekeeping,
                     "checkpoint": self._checkpoint}
        self.ckpt = CheckpointWriter(opts.checkpoint_path) if getattr(opts, "checkpoint_path", None) else None
        if self.fc.estimator_task_divisor:
            self.tasks.append(TaskSpec("estimator", self.rate_hz // self.fc.estimator_task_divisor,
                                       self.fc.estimator_task_offset, opts.estimator_budget_us))
            callbacks["estimator"] = self.fc.estimator_task
        if self.tlm is not None:
            rate = int(opts.telemetry_rate)
            self.tasks.append(TaskSpec("telemetry", rate, 0, 100.0))  # same steps as the plant logs
            callbacks["telemetry"] = self.tlm.task
        self.exec = Executive(self.rate_hz, self.tasks, callbacks, MonotonicClock())
        self.timesync = TimesyncStats()
        self.have_new = False
        self.last_sample_ns = 0
        self.safe_entries = 0
        self.safe_enter_delays_ms: list[float] = []
        self.duplicates_answered = 0
        self.commands_sent = 0
        self.end_seen = False
        self.last_step_done = -1
        self._rx_prev = self._tx_prev = 0
        self.rx_rate_hz = self.tx_rate_hz = 0.0
        self.resumed_from_step = None
        self.estimator_resets = 0
        self.last_period_error_ns = 0
        self.last_compute_ns = 0

    def resume(self, state: dict, meta: dict) -> None:
        """Warm restart from a checkpoint of this mission (fcs.checkpoint)."""
        self.fc.set_state(state)
        self.resumed_from_step = int(meta["step"])

    # -- tasks ------------------------------------------------------------------------------------
    def _control(self, tick: int, now_ns: int) -> None:
        ticker = self.exec.ticker
        if ticker is not None:
            self.last_period_error_ns = now_ns - ticker.deadline_ns
        self._control_body(tick, now_ns)
        self.last_compute_ns = monotonic_ns() - now_ns

    def _control_body(self, tick: int, now_ns: int) -> None:
        if self.opts.mode == "realtime":
            self._drain()
            if self.have_new:
                self._lock_phase(self.sample)
            if self.sample.step < tick:
                self.exec.perf.note_late_sample()  # the sample for this tick is not here (yet)
            if not self.have_new:
                self._check_sensor_timeout(now_ns)
                return
        if not self.have_new:
            return
        self.have_new = False
        s = self.sample
        if self.fc.safe_mode:
            self.fc.leave_safe_mode(s)
            if self.tlm is not None:
                self.tlm.event(EV_SAFE_MODE_OFF, s.step)
            self.log(f"sensor samples back at step {s.step}: safe mode off, observer re-seeded")
            self._send_heartbeat()  # a mode change is announced at once, not at the next 1 Hz beat
        cmd = self.fc.step(s, s.step)
        self.rec.record(s.step, self.fc)
        if self.ep.send(self.enc.encode_command(cmd)):
            self.commands_sent += 1
        self.last_step_done = s.step

    def _lock_phase(self, s: SensorSample) -> None:
        """Phase-lock the ticker to the plant's sample grid.

        The plant sends sample k at its tick k, never before, often a little after (a late wake-up,
        above all the first one). The earliest stamp_k - k * period seen so far is the best estimate
        of the plant's grid; each tick k runs `phase_us` after it. Moving the epoch between ticks
        is allowed by the ticker and counts no slip.
        """
        grid_ns = s.stamp_ns - s.step * self.period_ns
        if grid_ns < self.grid_ns - 20_000:
            self.grid_ns = grid_ns
            self.exec.ticker.set_epoch(grid_ns + self.phase_ns, 0)
            self.phase_relocks += 1

    def _check_sensor_timeout(self, now_ns: int) -> None:
        silence_ns = now_ns - self.last_sample_ns
        if not self.fc.safe_mode and silence_ns > self.opts.sensor_timeout_ms * 1e6:
            self.fc.enter_safe_mode()
            self.safe_entries += 1
            self._send_heartbeat()
            if self.tlm is not None:
                self.tlm.event(EV_SAFE_MODE_ON, silence_ns / 1e6)
            if len(self.safe_enter_delays_ms) < 100:
                self.safe_enter_delays_ms.append(silence_ns / 1e6)

    def _link(self, tick: int, now_ns: int) -> None:
        """Datagram rates over the last 0.1 s [Hz]."""
        self.rx_rate_hz = (self.ep.datagrams_in - self._rx_prev) * 10.0
        self.tx_rate_hz = (self.ep.datagrams_out - self._tx_prev) * 10.0
        self._rx_prev, self._tx_prev = self.ep.datagrams_in, self.ep.datagrams_out
        if self.tlm is not None:
            self.tlm.report_rejects()
        take = getattr(self.fc.estimator, "take_reset_event", None)
        if take is not None and take():  # the UKF re-initialised itself from the measurements
            self.estimator_resets += 1
            if self.tlm is not None:
                self.tlm.event(EV_ESTIMATOR_RESET, self.estimator_resets)

    def _send_heartbeat(self) -> None:
        self._send_msg(heartbeat(self.d, critical=self.fc.safe_mode,
                                 custom_mode=CUSTOM_MODE_SAFE if self.fc.safe_mode else CUSTOM_MODE_NORMAL))

    def _housekeeping(self, tick: int, now_ns: int) -> None:
        self._send_heartbeat()
        self._send_msg(timesync_request(self.d, monotonic_ns()))
        self.ep.send(self.enc.encode_link_status(now_ns // 1000, self.ep.datagrams_in, self.ep.datagrams_out,
                                                 self.rx.steps_skipped, 0, self.rx.counts))
        for e in self.exec.events.drain():
            self.log(self.exec.format_event(e))
            if self.tlm is not None:
                if e.code == EXEC_TASK_OVERRUN:
                    self.tlm.event(EV_TASK_OVERRUN, e.value)
                elif e.code == EXEC_SLIP:
                    self.tlm.event(EV_SLIP, e.value)
        collect_since_freeze(tick, now_ns)

    def _checkpoint(self, tick: int, now_ns: int) -> None:
        """Adaptive state to the writer thread (1 Hz; allocates a few kB, off the 1 kHz path)."""
        if self.ckpt is not None and self.last_step_done >= 0:
            self.ckpt.capture(self.fc.state(), {"mission": self.m.name, "estimator": self.m.fcs.estimator,
                                                "step": self.last_step_done})

    # -- receiving --------------------------------------------------------------------------------
    def _send_msg(self, msg) -> None:
        self.ep.send(self.enc.encode_message(msg))

    def _handle(self, n: int) -> int:
        """Decode one datagram; returns the reason code. A new sample sets have_new."""
        r = self.rx.decode(self.ep.rx_buf, n, self.sample)
        if r == R.ACCEPTED:
            self.have_new = True
            self.last_sample_ns = monotonic_ns()
            if self.grid_ns:
                self.arrival.record(self.ep.rx_mono_ns - self.grid_ns - self.sample.step * self.period_ns)
            if self.sample.plant_flags & PLANT_END_OF_RUN:
                self.end_seen = True
                self.have_new = False
        elif r == R.DUPLICATE and self.opts.mode == "lockstep":
            # The plant resent the sample we answered: our command was lost; answer again.
            if self.last_step_done >= 0 and self.ep.send(self.enc.encode_command(self.fc.cmd)):
                self.duplicates_answered += 1
        elif r == R.OTHER:
            msg = self.rx.other_message()
            if msg is not None and msg.get_type() == "TIMESYNC":
                if msg.tc1 == 0:
                    self._send_msg(timesync_reply(self.d, msg, monotonic_ns()))
                else:
                    self.timesync.on_reply(msg, monotonic_ns())
        return r

    def _drain(self) -> None:
        while True:
            n = self.ep.recv_nowait()
            if n < 0:
                return
            self._handle(n)

    def _hello_until_first_sample(self) -> None:
        """Speak first (the plant learns our address from an authentic HEARTBEAT), then wait."""
        deadline = time.monotonic() + self.opts.idle_timeout_s
        next_hello = 0.0
        while not self.have_new and not self.stop.is_set():
            now = time.monotonic()
            if now > deadline:
                raise PlantSilent(f"no sensor sample from 127.0.0.1:{self.opts.plant_port} "
                                  f"within {self.opts.idle_timeout_s:.0f} s")
            if now >= next_hello:
                self._send_msg(heartbeat(self.d))
                next_hello = now + 0.2
            n = self.ep.recv_wait(0.05)
            if n >= 0:
                self._handle(n)

    # -- loops ------------------------------------------------------------------------------------
    def run_lockstep(self) -> None:
        self._hello_until_first_sample()
        idle_s = self.opts.idle_timeout_s
        last_rx = time.monotonic()
        while not self.stop.is_set() and not self.end_seen:
            if self.have_new:
                self.exec.run_cycle(self.sample.step)
                if self.last_step_done >= self.m.n_steps - 1:
                    self._linger()
                    return
            n = self.ep.recv_wait(0.1, self.opts.spin_wait_us / 1e6)
            if n < 0:
                if time.monotonic() - last_rx > idle_s:
                    raise PlantSilent(f"lockstep: no datagram from the plant for {idle_s:.0f} s")
                continue
            last_rx = time.monotonic()
            self._handle(n)

    def _linger(self, seconds: float = 1.0) -> None:
        """After the last step: keep answering resends until the plant says the run is over."""
        t_end = time.monotonic() + seconds
        while not self.end_seen and not self.stop.is_set() and time.monotonic() < t_end:
            n = self.ep.recv_wait(0.05)
            if n >= 0:
                self._handle(n)

    def run_realtime(self) -> None:
        self._hello_until_first_sample()
        ticker = Ticker(self.period_ns, MonotonicClock(), int(self.opts.spin_margin_us * 1000))
        self.exec.ticker = ticker
        self.grid_ns = self.sample.stamp_ns - self.sample.step * self.period_ns
        ticker.set_epoch(self.grid_ns + self.phase_ns, 0)
        n_steps = self.m.n_steps

        def done() -> bool:
            if self.stop.is_set() or self.end_seen or self.last_step_done >= n_steps - 1:
                return True
            if monotonic_ns() - self.last_sample_ns > self.opts.idle_timeout_s * 1e9:
                raise PlantSilent(f"real time: no sensor sample for {self.opts.idle_timeout_s:.0f} s")
            return False

        self.exec.run(stop=done)

    # -- results ----------------------------------------------------------------------------------
    def summary(self) -> dict:
        ex = self.exec.summary()
        return {
            "mode": self.opts.mode,
            "mission": self.m.name,
            "estimator": self.m.fcs.estimator,
            "last_step": self.last_step_done,
            "commands_sent": self.commands_sent,
            "duplicates_answered": self.duplicates_answered,
            "end_of_run_seen": self.end_seen,
            "input_rejects": dict(zip(("non_finite", "out_of_range", "missing_channel"), self.fc.input_rejects)),
            "link_rejects": {**{k: v for k, v in R.counts_by_name(self.rx.counts).items() if v},
                             **({"foreign_source": self.ep.foreign_in} if self.ep.foreign_in else {})},
            "steps_skipped": self.rx.steps_skipped,
            "safe_mode_entries": self.safe_entries,
            "estimator_resets": self.estimator_resets,
            "safe_mode_entry_after_ms": self.safe_enter_delays_ms,
            "timesync": self.timesync.summary(),
            "phase_relocks": self.phase_relocks,
            "phase_us": self.phase_ns / 1000,
            "sample_arrival_after_grid_us": self.arrival.summary_us(),
            "achieved_rate_hz": round(ex["cycles_run"] / ex["span_s"], 2) if ex["span_s"] else None,
            "executive": ex,
            "telemetry": self.tlm.rec.summary() if self.tlm is not None else None,
            "checkpoint": self.ckpt.summary() if self.ckpt is not None else None,
            "resumed_from_step": self.resumed_from_step,
        }
