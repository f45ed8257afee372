"""The plant's node: the simulated vehicle's cycle on its executive, behind any link.

One node runs the sim-bridge process (over UDP, sim_bridge.app.fcs_link) and the in-process closed
loop (over an in-memory link, sim_bridge.tools.inprocess_loop). Cycle k (tick k) of the `vehicle` task:
integrate the intervals up to t_k with the held command (one, normally; more after a slip in real
time; RK4, zero-order hold), record them, and publish sensor sample k. Commands arrive through the
link's `on_command`: in real time the newest valid one is held (late ones counted) and the command
failsafe watches the silence (sim_bridge.app.failsafe); in lockstep the loop hands over exactly the
command for the last sample. The task table (checked at start-up):

  task          rate              does
  vehicle       loop (1 kHz)      integrate, record, publish the sample
  telemetry     --telemetry-rate  one row of the vehicle's status into the shared-memory ring
  gcs           --gcs-rate-hz     ATTITUDE / VFR_HUD / GLOBAL_POSITION_INT on the HIL link
  ground        loop (1 kHz)      the ground-station port (sim_bridge.app.gcs.port): its reads within their
                                  budget, its streams and answers, from the vehicle's status record
  housekeeping  1 Hz              HEARTBEAT, link rates, flood watch,
                                  replay state, reject events
"""
from __future__ import annotations

from fcs.icd.link_events import tell_flood
from fcs.icd.standard import heartbeat
from fcs.law.records import SensorSample
from fcs.runtime.event_ids import PLANT_LINK, PLANT_NODE
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.schedule import LOOP_RATE, TaskRow, task_table
from sim_bridge.app.command_history import CommandHistory
from sim_bridge.app.failsafe import TRIM
from sim_bridge.app.gcs.messages import GcsMessages
from sim_bridge.app.gcs.status import VehicleStatus
from sim_bridge.app.history import History
from sim_bridge.plant.params import PlantParams
from sim_bridge.plant.plant_sim import make_plant
from sim_bridge.plant.trim import trim

PLANT_TASKS = (      # the vehicle first on every tick: sample k leaves as soon as it is computed
    TaskRow("vehicle", LOOP_RATE, 0, 300.0),
    TaskRow("telemetry", "telemetry_rate_hz", 9, 100.0, needs="telemetry"),   # the fcs's offset: rows at the same instants
    TaskRow("gcs", "gcs_rate_hz", 2, 200.0, needs="link"),
    TaskRow("ground", LOOP_RATE, 0, 150.0, needs="ground"),
    TaskRow("housekeeping", 1, 3, 300.0, needs="link"),
)

# Events of the node, in its block (rendered by sim_bridge.app.telemetry's table); value in the comment.
# The link's flood watch tells with the link's codes (fcs.icd.link_events).
EV_FAILSAFE_HOLD = PLANT_NODE.code(0)    # command silence [ms]
EV_FAILSAFE_TRIM = PLANT_NODE.code(1)
EV_FAILSAFE_CLEAR = PLANT_NODE.code(2)
EV_FCS_CONNECTED = PLANT_NODE.code(3)
EV_DIVERGED = PLANT_NODE.code(4)         # time [s]
DEG = 57.29577951308232


class PlantStatus:
    """The vehicle and its link as the plant sees them, read by name (telemetry)."""

    __slots__ = ("_node",)

    def __init__(self, node: "PlantNode") -> None:
        self._node = node

    h_ft = property(lambda self: self._node.sim.integ.x[1])
    V_fps = property(lambda self: self._node.sim.integ.x[0])
    gamma_deg = property(lambda self: self._node.sim.integ.x[2] * DEG)
    alpha_deg = property(lambda self: self._node.sim.integ.x[3] * DEG)
    q_degps = property(lambda self: self._node.sim.integ.x[4] * DEG)
    theta_deg = property(lambda self: (self._node.sim.integ.x[2] + self._node.sim.integ.x[3]) * DEG)
    beta = property(lambda self: self._node.sim.integ.x[5])
    elevator_deg = property(lambda self: self._node.sim.elevator_rad * DEG)
    failsafe = property(lambda self: self._node.failsafe.state if self._node.failsafe is not None else 0)
    latency_us = property(lambda self: self._node.link.last_latency_ns / 1000.0)
    rx_rate_hz = property(lambda self: self._node.link.rates.rx_hz)
    tx_rate_hz = property(lambda self: self._node.link.rates.tx_hz)
    resends = property(lambda self: self._node.link.resends)
    late_commands = property(lambda self: self._node.late_commands)
    kernel_drops = property(lambda self: self._node.link.kernel_drops)
    unwanted_hz = property(lambda self: self._node.link.flood.unwanted_hz)


class _Quiet:
    def event(self, code: int, value: float = 0.0) -> None:
        pass

    def report_rejects(self) -> None:
        pass


class PlantNode:
    """The vehicle (PlantSim) + history + executive over `link`; `cycle(tick)` runs one executive cycle.

    failsafe: the real-time command failsafe (None in lockstep and in process); features: optional
    tasks ("link"; "telemetry" follows from telemetry_factory); timed=False: the executive does not read
    the clock (the in-process loop)."""

    def __init__(self, sc, link, clock, *, features=(), failsafe=None, telemetry_rate_hz: int = 100,
                 gcs_rate_hz: int = 10, telemetry_factory=None, ground_port=None, log=None,
                 timed: bool = True) -> None:
        self.sc = sc
        self.link = link
        self.sim = make_plant(sc)
        self.n = sc.n_steps
        self.dt_s = sc.dt_s
        self.hist = History(self.n)
        self.failsafe = failsafe
        self.log = log or (lambda msg: None)
        self.sample = SensorSample()
        self.status = PlantStatus(self)
        nominal = trim(PlantParams())
        self.trim_throttle, self.trim_elevator = nominal.beta, nominal.elevator_rad
        self.held_step, self.held_elev, self.held_thr = -1, self.sim.elevator_rad, self.sim.beta_c
        self._cmds = CommandHistory(self.held_elev, self.held_thr)   # by step: a slip's catch-up
        self.k = 0                    # intervals integrated = index of the next sample
        self.done = False             # the run is over (all steps, or the vehicle diverged)
        self._published = False       # sample 0 has gone out
        self.diverged = ""
        self.late_commands = 0        # commands that arrived after their interval had started
        self.missing_at_deadline = 0  # intervals integrated without their own command
        self.stale_commands = 0       # refused: they answer a sample older than the failsafe timeout
        self._fs_state = 0
        self.gcs = GcsMessages(link.d) if "link" in features else None
        link.on_command = self._on_command
        self.ground = ground_port
        self.vehicle = VehicleStatus(self.n, link.counts) if ground_port is not None else None
        rate_hz = int(round(1.0 / sc.dt_s))
        self.max_command_age_steps = failsafe.timeout_ns * rate_hz // 1_000_000_000 if failsafe is not None else 0
        feats = set(features) | ({"ground"} if ground_port is not None else set())
        self.tlm = telemetry_factory(self) if telemetry_factory is not None else None
        if self.tlm is not None:
            feats.add("telemetry")
        self.tasks = task_table(PLANT_TASKS, rate_hz, {"telemetry_rate_hz": telemetry_rate_hz,
                                                       "gcs_rate_hz": gcs_rate_hz}, feats)
        callbacks = {"vehicle": self._vehicle, "gcs": self._gcs, "ground": self._ground,
                     "housekeeping": self._housekeeping,
                     "telemetry": self.tlm.task if self.tlm is not None else None}
        self.exec = Executive(rate_hz, self.tasks, {t.name: callbacks[t.name] for t in self.tasks}, clock,
                              timed=timed)
        self._events = self.tlm if self.tlm is not None else _Quiet()
        self.cycle = self.exec.run_cycle     # cycle(tick): one executive cycle (the executive's own method)

    def connected(self) -> None:
        """The flight computer has spoken (an event in the telemetry)."""
        self._events.event(EV_FCS_CONNECTED)

    # -- commands -----------------------------------------------------------------------------------
    def _on_command(self, cmd, rx_mono_ns: int) -> None:
        """A valid command arrived: hold it if it is newer than the one held (real time: unless it
        answers a sample older than the failsafe timeout)."""
        if self.failsafe is not None:       # real time
            if cmd.step < self.k - self.max_command_age_steps:
                self.stale_commands += 1    # computed from state that old: never applied
                return
            self.link.record_latency(cmd, rx_mono_ns)
            self.failsafe.on_valid_command(rx_mono_ns)
            if cmd.step < self.k:
                self.late_commands += 1     # its interval has started: applied late
        if cmd.step > self.held_step:
            self.held_step, self.held_elev, self.held_thr = cmd.step, cmd.elevator_rad, cmd.throttle
            if self.failsafe is not None:   # real time: a slip's catch-up looks commands up by step
                self._cmds.push(cmd.step, cmd.elevator_rad, cmd.throttle)

    # -- tasks --------------------------------------------------------------------------------------
    def _vehicle(self, tick: int, now_ns: int) -> None:
        fs = 0
        if self.failsafe is not None:
            self.link.drain()               # everything that arrived since the last tick
            fs = self.failsafe.update(now_ns)
            self._failsafe_events(fs, now_ns)
            self.link.restrict_to_peer(fs == 0)  # a system call on a change only
        if self.k == 0 and not self._published:  # the first cycle, whatever its tick: sample 0 first
            self._published = True
            self._publish()
            return
        elev, thr = (self.trim_elevator, self.trim_throttle) if fs == TRIM else (self.held_elev, self.held_thr)
        while self.k < tick and self.k < self.n and not self.done:  # normally one interval; more after a slip
            if self.held_step != self.k and fs == 0 and self.failsafe is not None:
                self.missing_at_deadline += 1
            if self.held_step > self.k and fs != TRIM:
                # catching up a slip: step k happened before the newest command was computed (it is for
                # step held_step); k gets the command that held then
                e, t = self._cmds.at(self.k)
                self._integrate(e, t)
            else:
                self._integrate(elev, thr)
            if self.k < tick and self.k < self.n and not self.done:
                self._record_truth()        # a state between two ticks (after a slip)
        if self.done or self.k >= self.n:
            self.done = True
            return
        self._publish()

    def _integrate(self, elev: float, thr: float) -> None:
        """[t_k, t_k+1] with the command held; record it; check the envelope."""
        k, sim = self.k, self.sim
        self.hist.record_command(k, elev, thr)
        if self.gcs is not None:
            x = sim.integ.x
            self.gcs.integrate(x[0], x[2], self.dt_s)
        sim.elevator_rad = elev
        sim.beta_c = thr
        sim.advance()
        self.k = k + 1
        self.diverged = sim.diverged()
        if self.diverged:
            self.done = True
            t_s = self.k * self.dt_s
            self.log(f"vehicle left the envelope at t = {t_s:.3f} s: {self.diverged}")
            self._events.event(EV_DIVERGED, t_s)

    def _record_truth(self) -> None:
        self.hist.record_truth(self.k, self.k * self.dt_s, self.sim.integ.x)

    def _publish(self) -> None:
        s, sim = self.sample, self.sim
        sim.sample(s)
        s.plant_flags = self.failsafe.flags() if self.failsafe is not None else 0
        self.link.publish(s)
        k = self.k
        self.hist.record_truth(k, k * self.dt_s, sim.integ.x)

    def _failsafe_events(self, state: int, now_ns: int) -> None:
        if state != self._fs_state:
            code = (EV_FAILSAFE_CLEAR, EV_FAILSAFE_HOLD, EV_FAILSAFE_TRIM)[state]
            self._events.event(code, (now_ns - self.failsafe.last_valid_ns) / 1e6)
            self._fs_state = state

    def _gcs(self, tick: int, now_ns: int) -> None:
        for msg in self.gcs.messages(self.sim.t_us, self.sim.integ.x, self.sim.beta_c):
            self.link.send_message(msg)

    def _ground(self, tick: int, now_ns: int) -> None:
        """The ground-station port's cycle, from the vehicle's status (attribute writes only)."""
        s, x, sim, link = self.vehicle, self.sim.integ.x, self.sim, self.link
        s.t_us, s.V_fps, s.h_ft, s.gamma_rad, s.alpha_rad, s.q_radps = sim.t_us, x[0], x[1], x[2], x[3], x[4]
        s.elevator_rad, s.throttle = sim.elevator_rad, sim.beta_c
        s.failsafe = self.failsafe.state if self.failsafe is not None else 0
        s.sensors_valid, s.fcs_restarts = self.sample.valid, link.ep.peer_changes
        s.fcs_mode, s.fcs_heartbeat_ns = link.fcs_mode, link.fcs_heartbeat_ns
        s.link_datagrams_in, s.late_commands, s.missing_at_deadline = (link.ep.datagrams_in, self.late_commands,
                                                                       self.missing_at_deadline)
        s.step, s.diverged = self.k, self.diverged
        self.ground.service(s)

    def _housekeeping(self, tick: int, now_ns: int) -> None:
        critical = self.failsafe is not None and self.failsafe.state != 0
        self.link.send_message(heartbeat(self.link.d, critical=critical))
        tell_flood(self.link.housekeeping(), self.link.flood, PLANT_LINK, self._events.event, self.log,
                   "the plant's port")
        self._events.report_rejects()

    def finish(self, flags: int) -> None:
        """Tell the flight computer the run is over (a few times: it may be lost)."""
        s = self.sample
        for _ in range(3):
            self.sim.sample(s)
            s.plant_flags = flags | (self.failsafe.flags() if self.failsafe is not None else 0)
            self.link.publish(s)
        if self.ground is not None:
            self.ground.finish(f"end of run: {self.k} steps, {self.late_commands} late commands")

    def summary(self) -> dict:
        out = {
            "steps": self.k,
            "steps_planned": self.n,
            "sim_time_s": self.k * self.dt_s,
            "diverged": bool(self.diverged),
            "divergence_reason": self.diverged,
            "late_commands": self.late_commands,
            "missing_at_deadline": self.missing_at_deadline,
            "stale_commands_refused": self.stale_commands,
            "executive": self.exec.summary(),
            "telemetry": self.tlm.rec.summary() if self.tlm is not None else None,
            "gcs": self.ground.summary() if self.ground is not None else None,
            "period_error_us": self.exec.perf.period_error.summary_us(),
        }
        if self.failsafe is not None:
            out["failsafe"] = self.failsafe.summary()
        return out
