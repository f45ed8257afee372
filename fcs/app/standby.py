"""One lane of a redundant pair of flight computers (hot standby): its role, its status, its sync.

Two `fcs` processes fly the same mission: lane A (the primary, system 1) and lane B (`fcs --standby`,
system 3). Both receive every sample and run the same law on it; the plant decides which lane's
commands it applies and says so in every sample (`PLANT_LANE_B_ACTIVE` of plant_flags). `LaneRole`
reads that bit: a lane sends its command only while the plant's newest sample says it is the
active one (otherwise the command is computed, kept for a lockstep resend, counted as withheld and
not sent), so a standby never commands, and a lane that comes back after a stop finds itself the
standby and stays quiet.

`Lane` attaches to a node (fcs.app.node.FcsNode) as three tasks and one hook:
  lane           50 Hz   HSV_LANE_STATUS to the plant (the standby's liveness; in lockstep, every
                         20 steps, how far the standby has run: the plant's flow control); a CCDL hello
                         at 1 Hz
  cross_channel  10 Hz   active lane: a snapshot of its state (fcs.app.cross_channel), unless it is
                         in safe mode (no fresh samples: its state is no better than the standby's
                         own); standby in lockstep: its own state at the same step, to compare
  cross_channel_send     10 Hz, 4 ticks later: the active lane's snapshot to the other lane, as signed
                         chunks (the snapshot and the send together did not fit one slot: docs/standby.md)
  before_step    every sample, before the law: the newest snapshot from the active lane (real time:
                 applied, then the samples since its step replayed; lockstep: compared, never
                 applied: the lanes are equal bit for bit by running on the same inputs)

Why 10 Hz: between two syncs the lanes differ only through samples one of them missed (real time),
and the standby's elevator drift at each sync (`drift_elevator_deg`, in the summary) stays far below
the 0.5 deg takeover limit at 10 Hz; 10 frames of 250 bytes a snapshot are 25 kB/s on loopback and
a few hundred us of the active lane's time every 100 ms (two tasks of their own, budget 400 us each).
"""
from __future__ import annotations

from fcs.app.cross_channel import CrossChannelLink, LayoutError, StateLayout
from fcs.app.recorder import FCS_KEYS
from fcs.icd.codec import LANE_STATUS_NO_SYNC
from fcs.icd.mavlink_frame import PAYLOAD_OFFSET
from fcs.law.records import PLANT_LANE_B_ACTIVE, SensorSample

NO_SYNC = LANE_STATUS_NO_SYNC
RING_STEPS = 64              # samples kept for the replay after a sync (a snapshot arrives 1-3 steps late)
STATUS_RATE_HZ = 50
XCH_RATE_HZ = 10

# Events of a lane (rendered by fcs.app.telemetry's table); value: the step.
EV_LANE_ACTIVE = 21
EV_LANE_STANDBY = 22
_DEG = 57.29577951308232


class LaneRole:
    """Active or standby, from the plant's flag in each sample; what was withheld while standby."""

    __slots__ = ("lane", "active", "withheld", "changes")

    def __init__(self, lane: int) -> None:
        self.lane = lane
        self.active = lane == 0       # before the first sample: the primary commands, the standby waits
        self.withheld = 0
        self.changes: list[tuple[int, bool]] = []   # (step, active), bounded

    def is_active(self, plant_flags: int) -> bool:
        return bool(plant_flags & PLANT_LANE_B_ACTIVE) == (self.lane == 1)

    def update(self, plant_flags: int, step: int) -> None:
        a = bool(plant_flags & PLANT_LANE_B_ACTIVE) == (self.lane == 1)
        if a != self.active:
            self.active = a
            if len(self.changes) < 1000:
                self.changes.append((step, a))

    def summary(self) -> dict:
        return {"lane": "AB"[self.lane], "active_at_end": self.active, "commands_withheld": self.withheld,
                "role_changes": [{"step": s, "role": "active" if a else "standby"} for s, a in self.changes]}


class LaneStatusEncoder:
    """HSV_LANE_STATUS packed straight into the link's signing buffer (no message object)."""

    def __init__(self, frame, dialect) -> None:
        cls = dialect.MAVLink_hsv_lane_status_message
        if tuple(cls.ordered_fieldnames) != ("step", "sync_step", "withheld", "steps_skipped", "lane", "active"):
            raise ValueError("HSV_LANE_STATUS in the dialect does not match the lane status encoder")
        self.frame = frame
        self._id, self._crc, self._st = cls.id, cls.crc_extra, cls.unpacker

    def encode(self, step: int, sync_step: int, withheld: int, skipped: int, lane: int, active: bool):
        cap = 0xFFFFFFFF
        self._st.pack_into(self.frame.buf, PAYLOAD_OFFSET, max(0, min(step, cap)), sync_step, min(withheld, cap),
                           min(skipped, cap), lane, 1 if active else 0)
        return self.frame.finish(self._id, self._crc, self._st.size)


class Lane:
    """The standby machinery of one lane, attached to its node (see the module docstring)."""

    def __init__(self, lane: int, ccdl: CrossChannelLink | None, realtime: bool,
                 xch_rate_hz: float = XCH_RATE_HZ, log=None, standby_spin_margin_us: float | None = None) -> None:
        self.index = lane
        # real time: a standby sleeps between its cycles (a cold-cache cycle is fine when nothing is
        # applied) and leaves the CPU to the others; the active lane spins as configured
        self.standby_spin_ns = None if standby_spin_margin_us is None else int(standby_spin_margin_us * 1000)
        self._active_spin_ns = None
        self._ticker = None
        self.ccdl = ccdl
        self.realtime = realtime
        self.xch_rate_hz = xch_rate_hz if ccdl is not None else 0.0
        self.log = log or (lambda msg: None)
        self.features = ("lane", "cross_channel") if self.xch_rate_hz > 0 else ("lane",)
        self.node = self.fc = self.link = self.layout = self.status_enc = None
        self._ring = [SensorSample() for _ in range(RING_STEPS)]
        self._ring_tick = [-1] * RING_STEPS
        self._ring_n = 0
        self._pending = None            # (step, layout, data) from the active lane, not yet used
        self._snapshot = None           # (step, data): this lane's snapshot, taken and not yet sent
        self._own: dict[int, bytes] = {}   # lockstep: own state after a step, to compare
        self._theirs: dict[int, bytes] = {}
        self._was_active = lane == 0
        self.sync_step = NO_SYNC
        self.syncs_applied = 0
        self.steps_replayed = 0
        self.snapshots_stale = 0        # too old for the replay ring, or refused (layout)
        self.snapshots_ignored = 0      # arrived while this lane was the active one
        self.snapshots_withheld = 0     # not sent: this lane was the active one, in safe mode
        self.compared = 0
        self.identical = 0
        self.drift_max_deg = 0.0
        self.drift_last_deg = None
        self._status_runs = 0

    def attach(self, node) -> dict:
        """Bind to the node (before its executive is built); returns the task callbacks."""
        self.node, self.fc, self.link = node, node.fc, node.link
        self.layout = StateLayout(self.fc.state())
        self.status_enc = LaneStatusEncoder(self.link.enc.frame, self.link.d)
        # lockstep: a standby's ticks stop with the samples when the primary dies (the plant resends the
        # same one), and with them its 50 Hz status; answering each resend with a status keeps it eligible
        self.link.on_resend_withheld = self._send_status
        if self.ccdl is not None:
            self.ccdl.hello()
        return {"lane": self._status_task, "cross_channel": self._xch_task, "cross_channel_send": self._xch_send_task}

    # -- every sample, before the law ------------------------------------------------------------------
    def before_step(self, s: SensorSample, tick: int) -> None:
        role = self.link.role
        if self.node.exec.ticker is not self._ticker:
            self._adopt_ticker(self.node.exec.ticker, role.active)
        if role.active != self._was_active:
            self._role_changed(role.active, s.step)
        if self.ccdl is not None:
            snap = self.ccdl.poll()
            if snap is not None:
                if role.active:
                    self.snapshots_ignored += 1
                else:
                    self._pending = snap
            if self._pending is not None:
                if not self.realtime:
                    self._compare_pending()
                elif tick > self._pending[0]:
                    self._apply_pending()
        i = self._ring_n % RING_STEPS
        self._ring[i].copy_from(s)
        self._ring_tick[i] = tick
        self._ring_n += 1

    def _adopt_ticker(self, ticker, active: bool) -> None:
        self._ticker = ticker
        if ticker is not None and self.standby_spin_ns is not None:
            self._active_spin_ns = ticker.spin_margin_ns
            self._spin_for(active)

    def _spin_for(self, active: bool) -> None:
        if self._ticker is not None and self.standby_spin_ns is not None:
            self._ticker.spin_margin_ns = self._active_spin_ns if active else min(self.standby_spin_ns,
                                                                                 self._active_spin_ns)

    def _role_changed(self, active: bool, step: int) -> None:
        self._was_active = active
        self._spin_for(active)
        what = "active: its commands are applied" if active else "standby: its commands are withheld"
        self.log(f"lane {'AB'[self.index]} is {what} (plant's sample {step})")
        tlm = self.node.tlm
        if tlm is not None:
            tlm.event(EV_LANE_ACTIVE if active else EV_LANE_STANDBY, step)
        self._pending = None

    def _apply_pending(self) -> None:
        """Take the active lane's state after its cycle j, then re-run this lane's cycles since j (real
        time; each with the sample it ran on, so stale cycles replay as they ran)."""
        j, layout, data = self._pending
        self._pending = None
        if layout != self.layout.crc:
            self.snapshots_stale += 1
            return
        first = max(0, self._ring_n - RING_STEPS)
        if first > 0 and self._ring_tick[first % RING_STEPS] > j:
            self.snapshots_stale += 1   # cycles this lane ran after j are no longer in the ring
            return
        entries = [k for k in range(first, self._ring_n) if self._ring_tick[k % RING_STEPS] > j]
        try:
            state = self.layout.unpack(data)
        except LayoutError:
            self.snapshots_stale += 1
            return
        self._note_drift(j, state)
        fc = self.fc
        fc.set_state(state, warm_restart=False)
        for k in entries:
            fc.step(self._ring[k % RING_STEPS], self._ring_tick[k % RING_STEPS])
        self.steps_replayed += len(entries)
        self.syncs_applied += 1
        self.sync_step = j

    def _note_drift(self, j: int, state: dict) -> None:
        """How far this lane's elevator at step j was from the active lane's (before the sync) [deg]."""
        rec = self.node.rec
        if 0 <= j < rec.n_steps:
            mine = rec.value(j, "fcs_elevator_rad")
            if mine == mine:    # not NaN: this lane ran step j
                d = abs(float(state["cmd"]["elevator_rad"]) - float(mine)) * _DEG
                self.drift_last_deg = d
                if d > self.drift_max_deg:
                    self.drift_max_deg = d

    def _compare_pending(self) -> None:
        """Lockstep: the active lane's state after step j against this lane's own (never applied)."""
        j, layout, data = self._pending
        self._pending = None
        if layout != self.layout.crc:
            self.snapshots_stale += 1
            return
        self._theirs[j] = data
        self._match()

    def _match(self) -> None:
        for j in [j for j in self._theirs if j in self._own]:
            self.compared += 1
            if self._theirs.pop(j) == self._own.pop(j):
                self.identical += 1
        for d in (self._theirs, self._own):
            while len(d) > 4:
                d.pop(min(d))

    # -- tasks ------------------------------------------------------------------------------------------
    def _send_status(self) -> None:
        link = self.link
        link.ep.send(self.status_enc.encode(self.node.last_step_done, self.sync_step, link.role.withheld,
                                            link.rx.steps_skipped, self.index, link.role.active))

    def _status_task(self, tick: int, now_ns: int) -> None:
        self._send_status()
        self._status_runs += 1
        if self.ccdl is not None and self._status_runs % STATUS_RATE_HZ == 0:
            self.ccdl.hello()       # 1 Hz: a restarted other lane learns our address again

    def _xch_task(self, tick: int, now_ns: int) -> None:
        step = self.node.last_step_done
        if step < 0:
            return
        if self.link.role.active:
            if self.fc.safe_mode:
                self.snapshots_withheld += 1    # no fresh samples (stalled, cut off): nothing to teach the standby
                return
            self._snapshot = (step, self.layout.pack(self.fc.state()))
        elif not self.realtime:
            self._own[step] = self.layout.pack(self.fc.state())
            self._match()

    def _xch_send_task(self, tick: int, now_ns: int) -> None:
        """The snapshot taken by the cross_channel task, to the other lane (if this lane is still the active one)."""
        snap, self._snapshot = self._snapshot, None
        if snap is not None and self.link.role.active:
            self.ccdl.send_state(snap[0], self.layout.crc, snap[1])

    # -- results ----------------------------------------------------------------------------------------
    def summary(self) -> dict:
        out = {"lane": "AB"[self.index], "xch_rate_hz": self.xch_rate_hz,
               "state_bytes": self.layout.n_bytes if self.layout is not None else None,
               "syncs_applied": self.syncs_applied, "sync_step": None if self.sync_step == NO_SYNC else self.sync_step,
               "steps_replayed": self.steps_replayed, "snapshots_stale": self.snapshots_stale,
               "snapshots_ignored_while_active": self.snapshots_ignored,
               "snapshots_withheld_in_safe_mode": self.snapshots_withheld,
               "lockstep_compared": self.compared, "lockstep_identical": self.identical,
               "drift_elevator_deg_max": round(self.drift_max_deg, 6),
               "drift_elevator_deg_last": None if self.drift_last_deg is None else round(self.drift_last_deg, 6)}
        if self.ccdl is not None:
            out["cross_channel"] = self.ccdl.summary()
        return out

    def close(self) -> None:
        if self.ccdl is not None:
            self.ccdl.close()
