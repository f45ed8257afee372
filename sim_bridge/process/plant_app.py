"""The plant process: the simulated vehicle behind a MAVLink 2 UDP link (HIL hardware stand-in).

Lockstep: send sample k, integrate only when the command for step k arrives; resend sample k
(re-signed) every `resend_ms` until it does; give up with a clear error after `lockstep_timeout_s`.
Stale and duplicate commands are refused by step counter (fcs.link.codec), so lost, duplicated or
reordered datagrams cannot desynchronise the pair; the run is deterministic.
Real time: step on the wall clock at the fixed rate whatever the controller does; apply the newest
command (zero-order hold), count commands that arrive after their interval started as late, and
fall back to the command failsafe when commands stop (sim_bridge.process.failsafe).
Both: HEARTBEAT at 1 Hz, ATTITUDE / VFR_HUD / GLOBAL_POSITION_INT at 10 Hz on the HIL link, TIMESYNC
answers, every frame into the run's .tlog; with --gcs-port, a ground-station port
(sim_bridge/process/gcs_port.py) served once per step from a VehicleStatus the plant fills.
"""
from __future__ import annotations

import time

from fcs.executive.clock import MonotonicClock, monotonic_ns
from fcs.executive.histogram import LatencyHistogram
from fcs.executive.ticker import Ticker
from fcs.io_types import ActuatorCommand, SensorSample
from fcs.link import reasons as R
from fcs.link.codec import plant_codec
from fcs.link.endpoint import UdpEndpoint
from fcs.link.standard import heartbeat, timesync_reply
from fcs.link.tlog_writer import TlogWriter
from sim_bridge.history import History
from sim_bridge.params import PlantParams
from fcs.io_types import PLANT_END_OF_RUN as FLAG_END_OF_RUN
from sim_bridge.process.failsafe import TRIM, CommandFailsafe
from sim_bridge.process.gcs_messages import GcsMessages
from sim_bridge.process.gcs_options import port_from_options
from sim_bridge.process.gcs_status import VehicleStatus
from sim_bridge.runner import make_plant
from sim_bridge.trim import trim


class LinkGaveUp(RuntimeError):
    """Lockstep: the flight computer did not answer within the timeout."""


class PlantApp:
    def __init__(self, scenario, opts, key: bytes, log, stop, telemetry_factory=None) -> None:
        self.sc = scenario
        self.opts = opts
        self.log = log
        self.stop = stop
        self.plant = make_plant(scenario)
        self.n = scenario.n_steps
        self.dt_us = int(round(scenario.dt_s * 1e6))
        self.hist = History(self.n)
        self.enc, self.rx = plant_codec(key)
        self.d = self.rx.dialect
        self.ep = UdpEndpoint(opts.port, rx_timestamps=True)
        self.gcs_port = port_from_options(opts, scenario, self.d)  # None without --gcs-port
        self.gcs_status = VehicleStatus(self.n, self.rx.counts)
        self.tlog = TlogWriter(opts.tlog) if opts.tlog else None
        self.gcs = GcsMessages(self.d)
        self.sample = SensorSample()
        self.cmd = ActuatorCommand()
        self.latency = LatencyHistogram(n_bins=5000, bin_ns=1000)
        self.period_error = LatencyHistogram(n_bins=5000, bin_ns=1000)  # real time: wake-up after each tick
        nominal = trim(PlantParams())
        self.trim_throttle, self.trim_elevator = nominal.beta, nominal.elevator_rad
        self.failsafe = CommandFailsafe(opts.failsafe_timeout_ms, opts.failsafe_grace_ms)
        self.resends = 0
        self.late_commands = 0        # commands that arrived after their interval had started
        self.missing_at_deadline = 0  # intervals integrated without their own command
        self.steps_done = 0
        self.diverged = ""
        self.fcs_connected = False
        self.t_start_ns = 0
        self.t_end_ns = 0
        self.last_latency_ns = 0
        self._fs_state = 0
        self.tlm = telemetry_factory(self) if telemetry_factory is not None else None

    # -- I/O helpers (the loop's only I/O: datagrams and the tlog ring) -------------------------
    def _send(self, frame) -> None:
        self.ep.send(frame)
        if self.tlog is not None:
            self.tlog.append(frame)

    def _send_sample(self, flags: int = 0) -> None:
        s = self.sample
        self.plant.sample(s)
        s.plant_flags = flags | self.failsafe.flags()
        s.stamp_ns = monotonic_ns()
        self._send(self.enc.encode_sensor(s))

    def _receive(self, n: int) -> int:
        """Decode one datagram; authentic ones adopt the peer, go to the tlog and are handled."""
        r = self.rx.decode(self.ep.rx_buf, n, self.cmd)
        if R.is_authentic(r):
            self.ep.adopt_source()
            self.fcs_connected = True
            if self.tlog is not None:
                self.tlog.append(memoryview(self.ep.rx_buf)[:n])
            if r == R.OTHER:
                self._on_other()
        return r

    def _on_other(self) -> None:
        msg = self.rx.other_message()
        if msg is not None and msg.get_type() == "TIMESYNC" and msg.tc1 == 0:
            self._send(self.enc.encode_message(timesync_reply(self.d, msg, monotonic_ns())))
        elif msg is not None and msg.get_type() == "HEARTBEAT":  # the flight computer's mode, for the GCS
            self.gcs_status.fcs_mode = msg.custom_mode
            self.gcs_status.fcs_heartbeat_ns = monotonic_ns()

    def _gcs_status(self) -> VehicleStatus:
        """The ground-station port's view of this cycle (attribute writes only)."""
        s, x = self.gcs_status, self.plant.integ.x
        s.t_us, s.V_fps, s.h_ft, s.gamma_rad, s.alpha_rad, s.q_radps = self.plant.t_us, x[0], x[1], x[2], x[3], x[4]
        s.elevator_rad, s.throttle = self.plant.elevator_rad, self.plant.beta_c
        s.failsafe, s.sensors_valid, s.fcs_restarts = self.failsafe.state, self.sample.valid, self.ep.peer_changes
        s.link_datagrams_in, s.late_commands, s.missing_at_deadline = (self.ep.datagrams_in, self.late_commands,
                                                                       self.missing_at_deadline)
        s.step, s.diverged = self.steps_done, self.diverged
        return s

    def _periodic(self, k: int) -> None:
        """Decimated standard messages on the plant's step count (sim time)."""
        steps_per_s = max(1, int(round(1.0 / self.sc.dt_s)))
        x = self.plant.integ.x
        if k % steps_per_s == 0:
            self._send(self.enc.encode_message(heartbeat(self.d, critical=self.failsafe.state != 0)))
            self.ep.refresh_clock_offset()
        if k % max(1, steps_per_s // self.opts.gcs_rate_hz) == 0:
            for msg in self.gcs.messages(self.plant.t_us, x, self.plant.beta_c):
                self._send(self.enc.encode_message(msg))
        if self.gcs_port is not None:
            self.gcs_port.service(self._gcs_status())

    def _wait_for_fcs(self) -> None:
        """Until the first authentic message from the flight computer (it speaks first)."""
        deadline = time.monotonic() + self.opts.connect_timeout_s
        while not self.fcs_connected:
            if self.stop.is_set():
                return
            left = deadline - time.monotonic()
            if left <= 0:
                raise LinkGaveUp(f"no authentic message from the flight computer within "
                                 f"{self.opts.connect_timeout_s:.0f} s on port {self.ep.port}")
            n = self.ep.recv_wait(min(0.1, left))
            if n >= 0:
                self._receive(n)
        self.log(f"flight computer connected from {self.ep.peer[0]}:{self.ep.peer[1]}")
        if self.tlm is not None:
            from sim_bridge.process.plant_telemetry import EV_FCS_CONNECTED
            self.tlm.event(EV_FCS_CONNECTED)

    def _record_truth(self, k: int) -> None:
        self.hist.record_truth(k, k * self.sc.dt_s, self.plant.integ.x)
        if self.tlm is not None:
            self.tlm.sample()
            if k % 100 == 0:
                self.tlm.report_rejects()

    def _latency(self, cmd) -> None:
        self.last_latency_ns = self.ep.rx_mono_ns - cmd.stamp_ns
        self.latency.record(self.last_latency_ns)

    def _failsafe_events(self, state: int) -> None:
        if state == self._fs_state or self.tlm is None:
            self._fs_state = state
            return
        from sim_bridge.process.plant_telemetry import EV_FAILSAFE_CLEAR, EV_FAILSAFE_HOLD, EV_FAILSAFE_TRIM
        code = (EV_FAILSAFE_CLEAR, EV_FAILSAFE_HOLD, EV_FAILSAFE_TRIM)[state]
        self.tlm.event(code, (monotonic_ns() - self.failsafe.last_valid_ns) / 1e6)
        self._fs_state = state

    def _step_plant(self, k: int, elevator: float, throttle: float) -> None:
        """Integrate [t_k, t_k+1] with the command held; record it; check the envelope."""
        self.hist.record_command(k, elevator, throttle)
        x = self.plant.integ.x
        self.gcs.integrate(x[0], x[2], self.sc.dt_s)
        self.plant.elevator_rad = elevator
        self.plant.beta_c = throttle
        self.plant.advance()
        self.steps_done = k + 1
        if not self.diverged:
            self.diverged = self.plant.diverged()

    # -- lockstep ---------------------------------------------------------------------------------
    def run_lockstep(self) -> None:
        self._wait_for_fcs()
        self.t_start_ns = monotonic_ns()
        resend_s = self.opts.resend_ms / 1000.0
        max_silence_s = self.opts.lockstep_timeout_s
        cmd = self.cmd
        for k in range(self.n):
            if self.stop.is_set():
                break
            self._record_truth(k)
            self._send_sample()
            t_sent = time.monotonic()
            while True:
                n = self.ep.recv_wait(resend_s, self.opts.spin_wait_s)
                if n < 0:
                    if self.stop.is_set():
                        return
                    if time.monotonic() - t_sent > max_silence_s:
                        raise LinkGaveUp(f"lockstep: no command for step {k} within {max_silence_s:.1f} s "
                                         f"({self.resends} resends so far); giving up")
                    self.resends += 1
                    self._send(self.enc.encode_sensor(self.sample))  # same sample, fresh signature
                    continue
                if self._receive(n) == R.ACCEPTED:
                    if cmd.step == k:
                        self._latency(cmd)
                        break
                    # An authentic command for a later step cannot answer sample k (a flight
                    # computer bug): ignore it, and let the real answer for k still be accepted.
                    self.rx.last_step = k - 1
            self._step_plant(k, cmd.elevator_rad, cmd.throttle)
            self._periodic(k)
            if self.diverged:
                self._on_diverged((k + 1) * self.sc.dt_s)
                break
        self.t_end_ns = monotonic_ns()
        self._finish_run()

    # -- real time --------------------------------------------------------------------------------
    def run_realtime(self) -> None:
        self._wait_for_fcs()
        clock = MonotonicClock()
        period_ns = self.dt_us * 1000
        ticker = Ticker(period_ns, clock, int(self.opts.spin_margin_us * 1000))
        t0 = monotonic_ns() + 2 * period_ns
        ticker.set_epoch(t0, 0)
        self.t_start_ns = t0
        self.failsafe.arm(t0)
        held_elev, held_thr = self.plant.elevator_rad, self.plant.beta_c
        held_step = -1
        cmd = self.cmd
        self._record_truth(0)
        ticker.wait_next()
        self._send_sample()
        k = 0  # the last sample sent; its interval [t_k, t_k+1] is integrated at the next tick
        while k < self.n and not self.stop.is_set():
            tick = ticker.wait_next()
            self.period_error.record(monotonic_ns() - ticker.deadline_ns)
            while True:  # everything that arrived since the last tick
                n = self.ep.recv_nowait()
                if n < 0:
                    break
                if self._receive(n) == R.ACCEPTED:
                    self._latency(cmd)
                    self.failsafe.on_valid_command(self.ep.rx_mono_ns)
                    if cmd.step < k:
                        self.late_commands += 1  # its interval has started: applied late
                    if cmd.step > held_step:
                        held_step, held_elev, held_thr = cmd.step, cmd.elevator_rad, cmd.throttle
            state = self.failsafe.update(monotonic_ns())
            self._failsafe_events(state)
            elev, thr = (self.trim_elevator, self.trim_throttle) if state == TRIM else (held_elev, held_thr)
            while k < tick and k < self.n:  # normally one interval; more after a slip
                if held_step != k and state == 0:
                    self.missing_at_deadline += 1
                self._step_plant(k, elev, thr)
                k += 1
                if k < tick and k < self.n:  # a state between two ticks (after a slip)
                    self._record_truth(k)
                    self._periodic(k)
            if self.diverged:
                self._on_diverged(k * self.sc.dt_s)
                break
            if k < self.n:
                self._send_sample()  # first: the flight computer is waiting for it
                self._record_truth(k)
                self._periodic(k)
        self.t_end_ns = monotonic_ns()
        self.slips, self.ticks_skipped = ticker.slips, ticker.ticks_skipped
        self._finish_run()

    def _on_diverged(self, t_s: float) -> None:
        self.log(f"vehicle left the envelope at t = {t_s:.3f} s: {self.diverged}")
        if self.tlm is not None:
            from sim_bridge.process.plant_telemetry import EV_DIVERGED
            self.tlm.event(EV_DIVERGED, t_s)

    def _finish_run(self) -> None:
        """Tell the flight computer the run is over (a few times: it may be lost)."""
        for _ in range(3):
            self._send_sample(FLAG_END_OF_RUN)
        if self.gcs_port is not None:
            self.gcs_port.finish(f"end of run: {self.steps_done} steps, {self.late_commands} late commands")

    # -- results ----------------------------------------------------------------------------------
    def summary(self) -> dict:
        wall_s = max(1e-9, (self.t_end_ns - self.t_start_ns) / 1e9) if self.t_end_ns else 0.0
        out = {
            "mode": self.opts.mode,
            "steps": self.steps_done,
            "steps_planned": self.n,
            "sim_time_s": self.steps_done * self.sc.dt_s,
            "wall_time_s": round(wall_s, 4),
            "x_realtime": round(self.steps_done * self.sc.dt_s / wall_s, 3) if wall_s else None,
            "achieved_rate_hz": round(self.steps_done / wall_s, 2) if wall_s else None,
            "diverged": bool(self.diverged),
            "divergence_reason": self.diverged,
            "resends": self.resends,
            "late_commands": self.late_commands,
            "missing_at_deadline": self.missing_at_deadline,
            "latency_us": self.latency.summary_us(),
            "rejects": {k: v for k, v in R.counts_by_name(self.rx.counts).items() if v},
            "steps_skipped_by_fcs_commands": self.rx.steps_skipped,
            "datagrams_in": self.ep.datagrams_in,
            "datagrams_out": self.ep.datagrams_out,
            "peer_changes": self.ep.peer_changes,
            "failsafe": self.failsafe.summary(),
            "tlog_frames": self.tlog.frames_appended if self.tlog else 0,
            "tlog_dropped": self.tlog.frames_dropped if self.tlog else 0,
            "telemetry": self.tlm.rec.summary() if self.tlm is not None else None,
            "gcs": self.gcs_port.summary() if self.gcs_port is not None else None,
        }
        if self.period_error.count:
            out["period_error_us"] = self.period_error.summary_us()
        if hasattr(self, "slips"):
            out["slips"] = self.slips
            out["ticks_skipped"] = self.ticks_skipped
        return out

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
        self.ep.close()
        if self.gcs_port is not None:
            self.gcs_port.close()

