"""The plant's arbitration between two flight-computer lanes (hot standby): one active lane at a time.

The plant (the vehicle's actuator interface) applies the commands of the active lane only; a command
of the other lane is refused and counted, never applied. Lane A (the primary) is active at the start.
Time is injected (ns, CLOCK_MONOTONIC); the state machine reads no clock. docs/standby.md has the
measurements behind the figures.

A switch-over to the standby happens only when all of these hold at an `update` (once a plant cycle
in real time, at each resend in lockstep):
  1. the run is past its first `startup_grace_ms` (1 s: the processes' own start-up is not judged);
  2. the active lane has been silent (no applied command, or none since it became active) for more
     than `switch_ms` (35 ms) of the plant's *awake* time: the time between two updates counts at
     most `awake_cap_ms` (5 ms), so a stall of the plant itself (or of the whole machine, which
     stalls the active lane with it) is not taken for the lane's silence;
  3. the standby is fresh, healthy and in step:
       fresh    its HSV_LANE_STATUS (50 Hz) heard within `fresh_ms` (60 ms: two lost in a row);
       healthy  its last HEARTBEAT does not say safe mode (the lane has fresh samples);
       synced   its last sync (real time: the active lane's state, fcs.app.cross_channel) is at most
                `sync_window_steps` (1000) older than the active lane's last applied command, or it
                has none (lockstep: the lanes are equal bit for bit; start-up);
       steady   fresh without a break for `steady_ms` (500 ms) - and, for a deposed lane, since it
                was deposed: a lane that comes back is the standby first, and the switch-overs
                have that much hysteresis;
       in step  its status reports a step later than the active lane's last applied command: it runs
                samples the active lane no longer answers (a stall of the whole machine stops both).
A deposed lane that speaks again (a stopped one that resumes, one behind a link outage that ends) is
the standby; its commands are refused until the other fails in turn. The new lane commands only once
a sample says it is active (fcs.app.standby.LaneRole), and no switch back can come within `steady_ms`
of a switch-over, so the new lane's commands are never refused.

Why 35 ms: the takeover spec is the standby's first command applied within 50 ms of the primary's
last; the standby answers the first sample that says it is active within a period or two when it runs
(1-11 ms measured), so 35 ms leave 15 ms for it. A healthy primary here, under SCHED_FIFO with sleeping
loops and another process keeping a core busy, was silent for at most 13 ms in 10 minutes, and 28 ms
in 10 minutes while the host stole 2 % of the CPU time (docs/standby.md); under SCHED_OTHER with
spinning lanes up to 48 ms, which no threshold within the spec can tell from a dead lane.
`command_gaps_ms` and `max_awake_silence_ms` of the summary measure it on every run.
Each switch is kept (step, lanes, silence, and the takeover gap: from the deposed lane's last applied
command to the new lane's first) and counted; the caller turns it into events and log lines.
"""
from __future__ import annotations

from fcs.icd.codec import LANE_STATUS_NO_SYNC
from fcs.runtime.executive.histogram import LatencyHistogram

LANE_NAMES = "AB"
SWITCH_MS = 35.0                # the active lane's silence that deposes it (module docstring)
NO_SYNC = LANE_STATUS_NO_SYNC
_GAP_BIN_NS = 500_000           # the command-gap histogram: 0.5 ms bins up to 250 ms
_GAP_BINS = 500


class LaneArbiter:
    """One active lane of `n_lanes` (1 or 2); see the module docstring."""

    def __init__(self, n_lanes: int = 2, switch_ms: float = SWITCH_MS, alive_ms: float = 500.0,
                 startup_grace_ms: float = 1000.0, *, fresh_ms: float = 60.0, steady_ms: float = 500.0,
                 awake_cap_ms: float = 5.0, sync_window_steps: int = 1000) -> None:
        if n_lanes not in (1, 2):
            raise ValueError("a plant arbitrates between 1 and 2 lanes")
        if not (switch_ms > 0 and alive_ms > 0 and startup_grace_ms >= 0 and fresh_ms > 0 and steady_ms >= 0
                and awake_cap_ms > 0 and sync_window_steps >= 0):
            raise ValueError("lane switch, alive, fresh and awake times must be > 0, grace and steady >= 0")
        self.n = n_lanes
        self.switch_ns = int(switch_ms * 1e6)
        self.alive_ns = int(alive_ms * 1e6)          # lockstep flow control: a standby silent this long is gone
        self.grace_ns = int(startup_grace_ms * 1e6)
        self.fresh_ns = int(fresh_ms * 1e6)
        self.steady_ns = int(steady_ms * 1e6)
        self.awake_cap_ns = int(awake_cap_ms * 1e6)
        self.sync_window = int(sync_window_steps)
        self.active = 0
        self.active_since_ns = -1          # -1: not armed (no sample out yet)
        self.armed_ns = -1
        self.commanded_since_active = False
        self.awake_ns = 0                  # the plant's awake time since arming (module docstring, 2.)
        self._last_update_ns = -1
        self._silence_from_awake = 0       # awake_ns at the active lane's last applied command (or activation)
        self.last_applied_ns = [0] * n_lanes
        self.last_applied_step = [-1] * n_lanes
        self.last_heard_ns = [0] * n_lanes
        self.status_ns = [0] * n_lanes     # when the lane's last HSV_LANE_STATUS came
        self.status_step = [-1] * n_lanes
        self.sync_step = [NO_SYNC] * n_lanes
        self.safe = [False] * n_lanes      # its last HEARTBEAT said safe mode
        self.ok_since_ns = [-1] * n_lanes  # its status fresh without a break since (-1: not now)
        self.deposed_ns = [0] * n_lanes
        self.applied = [0] * n_lanes
        self.refused = [0] * n_lanes
        self.max_gap_ns = [0] * n_lanes    # largest gap between two applied commands of a lane, while active
        self.gaps = LatencyHistogram(_GAP_BINS, _GAP_BIN_NS)   # the active lane's command gaps [ns]
        self.max_awake_silence_ns = 0      # the largest awake silence of an active lane that was not deposed
        self.held_off = {"not_fresh": 0, "unhealthy": 0, "not_synced": 0, "not_steady": 0, "not_in_step": 0}
        self.switches: list[dict] = []     # bounded: the first 100
        self.n_switches = 0
        self._gap_from_ns = -1             # the deposed lane's last applied command (takeover gap pending)
        self._blocked = False              # the active lane is past switch_ns, no standby eligible (counted once)

    # -- what the plant hears ------------------------------------------------------------------------
    def arm(self, now_ns: int) -> None:
        """The first sample goes out: the active lane's silence is measured from now."""
        if self.active_since_ns < 0:
            self.active_since_ns = self.armed_ns = self._last_update_ns = now_ns

    def heard(self, lane: int, now_ns: int) -> None:
        """An authentic frame of `lane` (any message)."""
        self.last_heard_ns[lane] = now_ns

    def status(self, lane: int, now_ns: int, step: int, sync_step: int = NO_SYNC) -> None:
        """The lane's HSV_LANE_STATUS: the last step its law ran, the step of its last sync."""
        last = self.status_ns[lane]
        if self.ok_since_ns[lane] < 0 or last == 0 or now_ns - last > self.fresh_ns:
            self.ok_since_ns[lane] = now_ns      # a first status, or the first after a break: steady from now
        self.last_heard_ns[lane] = self.status_ns[lane] = now_ns
        self.status_step[lane] = step
        self.sync_step[lane] = sync_step

    def mode(self, lane: int, safe: bool) -> None:
        """The lane's HEARTBEAT: in safe mode (no fresh samples, commands held) or not."""
        self.safe[lane] = bool(safe)

    def command(self, lane: int, now_ns: int, step: int) -> bool:
        """A valid command of `lane`: True if it is to be applied (the lane is the active one)."""
        self.awake(now_ns)                   # the plant is reading it: awake up to now
        self.last_heard_ns[lane] = now_ns
        if lane != self.active:
            self.refused[lane] += 1
            return False
        last = self.last_applied_ns[lane]
        if self.commanded_since_active:
            gap = now_ns - last
            self.gaps.record(gap)
            if gap > self.max_gap_ns[lane]:
                self.max_gap_ns[lane] = gap
        silence = self.awake_ns - self._silence_from_awake
        if silence > self.max_awake_silence_ns:
            self.max_awake_silence_ns = silence
        self._silence_from_awake = self.awake_ns
        self._blocked = False
        self.last_applied_ns[lane] = now_ns
        self.last_applied_step[lane] = step
        self.applied[lane] += 1
        if not self.commanded_since_active:
            self.commanded_since_active = True
            if self._gap_from_ns >= 0 and self.switches and self.switches[-1].get("to") == LANE_NAMES[lane]:
                sw = self.switches[-1]
                sw["takeover_gap_ms"] = (now_ns - self._gap_from_ns) / 1e6
                sw["first_command_step"] = step
            self._gap_from_ns = -1
        return True

    # -- judging ------------------------------------------------------------------------------------
    def silence_ns(self, now_ns: int) -> int:
        """Wall time since the active lane's last applied command (or since it became active)."""
        a = self.active
        ref = self.last_applied_ns[a] if self.commanded_since_active else self.active_since_ns
        return now_ns - ref

    def awake_silence_ns(self) -> int:
        """The plant's awake time since the active lane's last applied command (or its activation)."""
        return self.awake_ns - self._silence_from_awake

    def _fresh(self, lane: int, now_ns: int) -> bool:
        return self.status_ns[lane] > 0 and now_ns - self.status_ns[lane] <= self.fresh_ns

    def why_not(self, lane: int, now_ns: int) -> str | None:
        """None if `lane` may take over now, else the first reason it may not (module docstring, 3.)."""
        if not self._fresh(lane, now_ns):
            return "not_fresh"
        if self.safe[lane]:
            return "unhealthy"
        sync, ref = self.sync_step[lane], self.last_applied_step[self.active]
        if sync != NO_SYNC and ref >= 0 and sync + self.sync_window < ref:
            return "not_synced"
        since = self.ok_since_ns[lane]
        if since < 0 or now_ns - since < self.steady_ns or since <= self.deposed_ns[lane]:
            return "not_steady"
        if self.status_step[lane] <= self.last_applied_step[self.active]:
            return "not_in_step"
        return None

    def eligible(self, lane: int, now_ns: int) -> bool:
        return self.why_not(lane, now_ns) is None

    def awake(self, now_ns: int) -> None:
        """The plant is running at `now_ns` (each update, each sample sent): its awake time grows by the
        time since the last call, at most awake_cap_ms."""
        if self.active_since_ns >= 0:
            self.awake_ns += min(max(0, now_ns - self._last_update_ns), self.awake_cap_ns)
            self._last_update_ns = now_ns

    def update(self, now_ns: int, step: int) -> bool:
        """Arbitrate at `now_ns` (before sample `step` goes out); True if the active lane changed."""
        if self.n == 1 or self.active_since_ns < 0:
            return False
        self.awake(now_ns)
        other = 1 - self.active
        silence = self.awake_silence_ns()
        if silence <= self.switch_ns or now_ns - self.armed_ns < self.grace_ns:
            return False
        why = self.why_not(other, now_ns)
        if why is not None:
            if not self._blocked:
                self._blocked = True
                self.held_off[why] += 1      # a silence the standby could not cover, by reason (once each)
            return False
        old = self.active
        wall = self.silence_ns(now_ns)
        self.deposed_ns[old] = now_ns
        self.ok_since_ns[old] = -1         # steady again only from its next status on
        self._gap_from_ns = self.last_applied_ns[old] if self.applied[old] else -1
        self.active, self.active_since_ns, self.commanded_since_active = other, now_ns, False
        self._silence_from_awake = self.awake_ns
        self.n_switches += 1
        if len(self.switches) < 100:
            self.switches.append({"n": self.n_switches, "step": step, "from": LANE_NAMES[old],
                                  "to": LANE_NAMES[other], "silence_ms": wall / 1e6, "awake_silence_ms": silence / 1e6,
                                  "t_mono_ns": now_ns, "takeover_gap_ms": None, "first_command_step": None,
                                  # what the deposed lane last said of itself (a dead lane: long ago; a lane
                                  # that lost its samples: recently, and in safe mode)
                                  "from_last_step": self.last_applied_step[old],
                                  "from_status_age_ms": (now_ns - self.status_ns[old]) / 1e6 if self.status_ns[old] else None,
                                  "from_safe_mode": self.safe[old], "to_status_step": self.status_step[other]})
        return True

    def summary(self) -> dict:
        g = self.gaps
        ms = (lambda v: None if v is None else round(v / 1e6, 3))
        counts = g.counts
        above = {f">={t} ms": int(counts[1 + t * 2:].sum()) for t in (5, 10, 20, 30)}
        return {"lanes": self.n, "active_at_end": LANE_NAMES[self.active], "switch_ms": self.switch_ns / 1e6,
                "fresh_ms": self.fresh_ns / 1e6, "steady_ms": self.steady_ns / 1e6,
                "awake_cap_ms": self.awake_cap_ns / 1e6, "alive_ms": self.alive_ns / 1e6,
                "switch_overs": self.n_switches, "switches": self.switches,
                "commands_applied": dict(zip(LANE_NAMES, self.applied)),
                "commands_refused_not_active": dict(zip(LANE_NAMES, self.refused)),
                "max_command_gap_ms": {LANE_NAMES[i]: self.max_gap_ns[i] / 1e6 for i in range(self.n)},
                "command_gaps_ms": {"count": g.count, "p50": ms(g.percentile_ns(50)), "p99": ms(g.percentile_ns(99)),
                                    "p99.9": ms(g.percentile_ns(99.9)), "p99.99": ms(g.percentile_ns(99.99)),
                                    "max": ms(g.max_ns), **above},
                "max_awake_silence_ms": round(self.max_awake_silence_ns / 1e6, 3),
                "silences_not_covered": {k: v for k, v in self.held_off.items() if v}}
