"""The flight computer's node: the control cycle on its executive, behind any link.

One node runs the fcs process (over UDP, fcs.app.plant_link) and the in-process closed loop (over an
in-memory link, sim_bridge.tools.inprocess_loop): the same task table, the same control task, the same
recorder, so lockstep and in-process histories are equal by construction. The task table (checked at
start-up by fcs.runtime.executive.schedule; a task whose feature is off is not in the table):

  task          rate             does
  control       loop (1 kHz)     newest sample -> estimator -> guidance (24) -> DSC + PI -> command
  estimator     the estimator's  the UKF's 50 Hz correction (only with a slow estimator task; compiled)
  telemetry     --telemetry-rate one row of signals into the shared-memory ring
  link          10 Hz            datagram rates, new rejects and estimator resets -> events
  heartbeat     1 Hz             HEARTBEAT and a TIMESYNC request                            } housekeeping:
  link_status   1 Hz             HSV_LINK_STATUS and the next PARAM_VALUE                    } one rate group,
  link_watch    1 Hz             flood watch (/proc/net/udp), replay state to its writer     } each part in a
  events        1 Hz             executive events -> log lines and telemetry events          } slot of its own
  gc            1 Hz             the objects made since gc.freeze() collected                }
  checkpoint    1 Hz             adaptive state to the checkpoint writer thread
  lane          50 Hz            one lane of a redundant pair (fcs.app.standby): HSV_LANE_STATUS to the plant
  cross_channel 10 Hz            ... and a snapshot of the active lane's state for the standby
  cross_channel_send 10 Hz       ... sent over the cross-channel link 4 ticks later (one slot could not hold both)
Every slow task has its own offset (no two share a tick, none shares the control task's code); a slow task
whose tick is skipped runs on the first tick after (fcs.runtime.executive.executive).

Safe mode (real time): no valid sample for `sensor_timeout_ms`, a stall of this process longer than
that, or a sample older than that for its tick (fcs.app.watchdog) -> hold the last commands, adaptation
and integrators frozen; on the next fresh sample the observer is re-seeded and the commands fade back
in. A cycle that itself ran longer than that sends no command (it would be stale).
"""
from __future__ import annotations

from fcs.app.recorder import FcsRecorder
from fcs.app.watchdog import CycleWatchdog
from fcs.icd.link_events import tell_flood
from fcs.law.flight_computer import make_flight_computer
from fcs.law.input_check import REASONS
from fcs.law.mission import Mission
from fcs.law.signals import SignalView
from fcs.runtime.event_ids import FCS_LINK, FCS_NODE
from fcs.runtime.executive import events as exec_events
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.perf import C_LATE_SAMPLES
from fcs.runtime.executive.phases import M_LAW_DONE, M_RECORDED, M_SENT, M_TASK_START, M_WATCHED, fcs_phase_ring
from fcs.runtime.executive.realtime import collect_since_freeze
from fcs.runtime.executive.schedule import LOOP_RATE, TaskRow, task_table

FCS_TASKS = (
    TaskRow("control", LOOP_RATE, 0, "control_budget_us"),
    TaskRow("estimator", "estimator_rate_hz", 5, "estimator_budget_us", needs="estimator"),
    TaskRow("telemetry", "telemetry_rate_hz", 9, 250.0, needs="telemetry"),
    TaskRow("link", 10, 3, 200.0, needs="link"),
    TaskRow("heartbeat", 1, 7, 300.0, needs="link"),
    TaskRow("link_status", 1, 107, 400.0, needs="link"),
    TaskRow("link_watch", 1, 207, 300.0, needs="link"),
    TaskRow("events", 1, 307, 400.0, needs="link"),
    TaskRow("gc", 1, 407, 200.0, needs="link"),
    TaskRow("checkpoint", 1, 500, 600.0, needs="checkpoint"),
    TaskRow("lane", 50, 13, 100.0, needs="lane"),
    TaskRow("cross_channel", "xch_rate_hz", 17, 400.0, needs="cross_channel"),
    TaskRow("cross_channel_send", "xch_rate_hz", 21, 400.0, needs="cross_channel"),
)
LINK_TASK_RATE_HZ = 10.0
# the UKF's 50 Hz correction, compiled (fcs.law.kernels.ukf_correct): 59 us p50, 88 us p99 in a real-time
# run of real-step (docs/timing.md); the reference kernels' filterpy takes 0.7-1.4 ms (--estimator-budget-us)
ESTIMATOR_BUDGET_US = 200.0

# Events of the node, in its block (rendered by fcs.app.telemetry's table); value in the comment. The
# executive's overruns and slips go on to telemetry with its own codes (already throttled by it), the
# link's flood watch with the link's (fcs.icd.link_events).
EV_SAFE_MODE_ON = FCS_NODE.code(0)      # sensor silence when entered [ms]
EV_SAFE_MODE_OFF = FCS_NODE.code(1)     # step at which samples came back
EV_ESTIMATOR_RESET = FCS_NODE.code(2)   # resets so far (the UKF's covariance went bad; re-initialised)
EV_STALL = FCS_NODE.code(3)             # this process did not run for [ms] (a cycle started that late)
EV_STALE_SAMPLE = FCS_NODE.code(4)      # age of a sample too old to act on [ms]
EV_TASK_OVERRUN_FIRST = FCS_NODE.code(20)   # + the task's row in FCS_TASKS: that task overran its budget [us]
TASK_OVERRUN_EVENTS = {t.name: EV_TASK_OVERRUN_FIRST + i for i, t in enumerate(FCS_TASKS)}
TO_TELEMETRY = (exec_events.EV_TASK_OVERRUN, exec_events.EV_SLIP)   # executive events passed on


class FcsStatus:
    """The node's own status, read by name (telemetry): last cycle's timing and the link's figures."""

    __slots__ = ("period_error_us", "_node")

    def __init__(self, node: "FcsNode") -> None:
        self.period_error_us = 0.0
        self._node = node

    @property
    def compute_us(self) -> float:
        """The present cycle's control task so far [us] (real time; its phase marks), else 0."""
        ring = self._node.phases
        if ring is None:
            return 0.0
        raw, j = ring.raw, ring.j
        return float(raw[j + M_RECORDED] - raw[j + M_TASK_START]) / 1000.0

    overruns = property(lambda self: self._node.exec.perf.task_overruns_total)
    late_samples = property(lambda self: self._node.exec.perf.counter(C_LATE_SAMPLES))
    rx_rate_hz = property(lambda self: self._node.link.rates.rx_hz)
    tx_rate_hz = property(lambda self: self._node.link.rates.tx_hz)
    foreign_in = property(lambda self: self._node.link.foreign_in)
    kernel_drops = property(lambda self: self._node.link.kernel_drops)
    unwanted_hz = property(lambda self: self._node.link.flood.unwanted_hz)


class _Quiet:
    """Telemetry stand-in when telemetry is off: events go nowhere."""

    def event(self, code: int, value: float) -> None:
        pass

    def report_rejects(self) -> None:
        pass


class FcsNode:
    """FlightComputer + recorder + executive over `link`; `cycle(tick)` runs one executive cycle.

    clock: the executive's clock (MonotonicClock; its compute times are the perf figures); timed=False: the
    executive does not read it (the in-process loop: simulated time only).
    features: which optional tasks exist ("link", "checkpoint"; "estimator" and "telemetry" follow
    from the mission and `telemetry`). budgets: control_budget_us, estimator_budget_us [us].
    """

    def __init__(self, mission: Mission, link, clock, *, features=(), budgets=None, realtime: bool = False,
                 sensor_timeout_ms: float = 20.0, telemetry_rate_hz: int = 100, telemetry_factory=None,
                 checkpoint=None, log=None, lane=None, timed: bool = True) -> None:
        self.m = mission
        self.link = link
        self.fc = make_flight_computer(mission.fcs, mission.schedule)
        # the compiled law's signals live in one array its kernel writes every cycle: one row copy
        live = self.fc.signal_array if isinstance(self.fc.signals, SignalView) else None
        self.rec = FcsRecorder(mission.n_steps, live)
        self.status = FcsStatus(self)
        self.realtime = realtime
        self.sensor_timeout_ns = int(sensor_timeout_ms * 1e6)
        self.ckpt = checkpoint
        self.log = log or (lambda msg: None)
        self.rate_hz = int(round(1.0 / mission.dt_s))
        self.safe_entries = 0
        self.safe_enter_delays_ms: list[float] = []
        self.estimator_resets = 0
        self.last_step_done = -1
        self.resumed_from_step = None
        feats = set(features)
        est_rate = self.fc.estimator.correct_rate_hz
        if est_rate:
            feats.add("estimator")
        self.tlm = telemetry_factory(self) if telemetry_factory is not None else None
        if self.tlm is not None:
            feats.add("telemetry")
        self.lane = lane                # one lane of a redundant pair (fcs.app.standby.Lane), or None
        lane_tasks = lane.attach(self) if lane is not None else {}
        feats.update(lane.features if lane is not None else ())
        values = {"estimator_rate_hz": est_rate, "telemetry_rate_hz": telemetry_rate_hz,
                  "xch_rate_hz": lane.xch_rate_hz if lane is not None else 0.0,
                  "control_budget_us": 300.0, "estimator_budget_us": ESTIMATOR_BUDGET_US, **(budgets or {})}
        self.tasks = task_table(FCS_TASKS, self.rate_hz, values, feats)
        callbacks = {"control": self._control_rt if realtime else self._control, "estimator": self.fc.estimator_task,
                     "link": self._link, "heartbeat": self._heartbeat, "link_status": self._link_status,
                     "link_watch": self._link_watch, "events": self._exec_events, "gc": collect_since_freeze,
                     "checkpoint": self._checkpoint, "telemetry": self.tlm.task if self.tlm is not None else None,
                     **lane_tasks}
        self.exec = Executive(self.rate_hz, self.tasks, {t.name: callbacks[t.name] for t in self.tasks}, clock,
                              timed=timed)
        self._events = self.tlm if self.tlm is not None else _Quiet()
        self._overrun_event = tuple(TASK_OVERRUN_EVENTS[t.name] for t in self.tasks)   # by the executive's task id
        self.watchdog = CycleWatchdog(self.exec.period_ns, self.sensor_timeout_ns) if realtime else None
        self.phases = fcs_phase_ring() if realtime else None    # where a real-time cycle's time goes
        # cycle(tick): one executive cycle for base tick `tick` (lockstep / in process: the sample's step),
        # the executive's own method (no frame of the node's around it: the in-process loop calls it 2x a step)
        self.cycle = self.exec.run_cycle

    # -- the cycle ----------------------------------------------------------------------------------
    def resume(self, state: dict, meta: dict) -> None:
        """Warm restart from a checkpoint of this mission (fcs.app.checkpoint)."""
        self.fc.set_state(state)
        self.resumed_from_step = int(meta["step"])

    # -- tasks --------------------------------------------------------------------------------------
    def _control(self, tick: int, now_ns: int) -> None:
        """The control task in lockstep and in process: one cycle per sample, at the sample's step."""
        link = self.link
        if link.have_new:
            link.have_new = False
            self._step(link.sample, link.sample.step)

    def _control_rt(self, tick: int, now_ns: int) -> None:
        """The control task in real time. The pacer (fcs.app.pacer) started this cycle when its sample
        arrived (tick = the sample's step) or at its deadline without it (tick ahead of the newest sample:
        a stale cycle, which runs the law on the newest data there is: fcs.law.flight_computer, time
        base); only before the first sample and in safe mode is there no law cycle. Each phase's end is
        marked in the phase ring."""
        ring = self.phases
        row, j = ring.row, ring.j
        row[j + M_TASK_START] = now_ns
        ticker = self.exec.ticker
        if ticker is not None:
            self.status.period_error_us = (now_ns - ticker.deadline_ns) / 1000.0
        link = self.link
        self._watch(tick, now_ns)
        t = self.exec.clock.now_ns()
        row[j + M_WATCHED] = t
        if tick > self.last_step_done:
            if link.have_new:
                link.have_new = False
                self._step(link.sample, tick, row, j)
                return
            self._watch_sensor_silence(now_ns)
            if not self.fc.safe_mode and self.last_step_done >= 0:
                self._step(link.sample, tick, row, j)    # a stale cycle on the newest data
                return
        row[j + M_LAW_DONE] = row[j + M_SENT] = row[j + M_RECORDED] = t

    def _step(self, s, tick: int, row=None, j: int = 0) -> None:
        fc = self.fc
        if fc.safe_mode:
            fc.leave_safe_mode(s)
            self._events.event(EV_SAFE_MODE_OFF, s.step)
            self.log(f"sensor samples back at step {s.step}: safe mode off, observer re-seeded")
            self.link.announce_mode(False)  # a mode change is announced at once, not at the next 1 Hz beat
        if self.lane is not None:
            self.lane.before_step(s, tick)     # the other lane's state (standby), the replay ring
        cmd = fc.step(s, tick)
        now = self.exec.clock.now_ns
        if row is not None:
            row[j + M_LAW_DONE] = now()
        w = self.watchdog
        if w is None or not w.overdue(now()):   # (a cycle past its timeout sends nothing)
            self.link.send_command(cmd)         # first: the record is not on the sample-to-command path
        if row is not None:
            row[j + M_SENT] = now()
        self.rec.record(tick, fc.signals)
        self.last_step_done = tick
        if row is not None:
            row[j + M_RECORDED] = now()

    # -- watchdogs (real time; fcs.app.watchdog) ----------------------------------------------------
    def _watch(self, tick: int, now_ns: int) -> None:
        """A stall of this process, or a sample too old for the tick: safe mode, nothing acted on."""
        w, link = self.watchdog, self.link
        gap = w.cycle(tick, now_ns)
        if gap:
            ms = gap * self.exec.period_ns / 1e6
            self._events.event(EV_STALL, ms)
            self._enter_safe_mode(ms)
        if link.have_new and not w.fresh(link.sample.step, tick, now_ns):
            link.have_new = False
            age_ms = (tick - link.sample.step) * self.exec.period_ns / 1e6
            if not self.fc.safe_mode:
                self._events.event(EV_STALE_SAMPLE, age_ms)
            self._enter_safe_mode(age_ms)

    def _watch_sensor_silence(self, now_ns: int) -> None:
        silence_ns = now_ns - self.watchdog.last_fresh_ns
        if silence_ns > self.sensor_timeout_ns:
            self._enter_safe_mode(silence_ns / 1e6)

    def _enter_safe_mode(self, after_ms: float) -> None:
        if self.fc.safe_mode:
            return
        self.fc.enter_safe_mode()
        self.safe_entries += 1
        self.link.announce_mode(True)
        self._events.event(EV_SAFE_MODE_ON, after_ms)
        if len(self.safe_enter_delays_ms) < 100:
            self.safe_enter_delays_ms.append(after_ms)

    def _link(self, tick: int, now_ns: int) -> None:
        self.link.rates.update(1.0 / LINK_TASK_RATE_HZ)
        self._events.report_rejects()
        if self.fc.estimator.take_reset_event():  # the UKF re-initialised itself from the measurements
            self.estimator_resets += 1
            self._events.event(EV_ESTIMATOR_RESET, self.estimator_resets)

    # -- the housekeeping rate group: one part per 1 Hz slot ------------------------------------------
    def _heartbeat(self, tick: int, now_ns: int) -> None:
        self.link.beat(self.fc.safe_mode)

    def _link_status(self, tick: int, now_ns: int) -> None:
        self.link.report(now_ns)

    def _link_watch(self, tick: int, now_ns: int) -> None:
        tell_flood(self.link.watch(), self.link.flood, FCS_LINK, self._events.event, self.log, "the fcs's port")

    def _exec_events(self, tick: int, now_ns: int) -> None:
        for e in self.exec.events.drain():
            self.log(self.exec.format_event(e))
            if e.code == exec_events.EV_TASK_OVERRUN and 0 <= e.task_id < len(self._overrun_event):
                self._events.event(self._overrun_event[e.task_id], e.value)    # the recording names the task
            elif e.code in TO_TELEMETRY:
                self._events.event(e.code, e.value)

    def _checkpoint(self, tick: int, now_ns: int) -> None:
        """Adaptive state to the writer thread (1 Hz; allocates a few kB, off the 1 kHz path)."""
        if self.last_step_done >= 0:
            self.ckpt.capture(self.fc.state(), {"mission": self.m.name, "estimator": self.m.fcs.estimator,
                                                "step": self.last_step_done})

    # -- results ------------------------------------------------------------------------------------
    def summary(self) -> dict:
        ex = self.exec.summary()
        return {
            "mission": self.m.name,
            "estimator": self.m.fcs.estimator,
            "last_step": self.last_step_done,
            "law_cycles": self.fc.cycles,
            "stale_cycles": self.fc.stale_cycles,    # run on a sample already used (its successor late)
            "late_samples": self.fc.late_samples,    # fresh samples used after their own cycle
            "input_rejects": dict(zip(REASONS, self.fc.input_rejects)),
            "safe_mode_entries": self.safe_entries,
            "estimator_resets": self.estimator_resets,
            "safe_mode_entry_after_ms": self.safe_enter_delays_ms,
            "watchdog": self.watchdog.summary() if self.watchdog is not None else None,
            "achieved_rate_hz": round(ex["cycles_run"] / ex["span_s"], 2) if ex["span_s"] else None,
            "executive": ex,
            "phases_us": self.phases.summary() if self.phases is not None else None,
            "telemetry": self.tlm.rec.summary() if self.tlm is not None else None,
            "checkpoint": self.ckpt.summary() if self.ckpt is not None else None,
            "resumed_from_step": self.resumed_from_step,
            "lanes": self.lane.summary() if self.lane is not None else None,
        }
