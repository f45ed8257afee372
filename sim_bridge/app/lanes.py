"""The plant's arbitration between two flight-computer lanes (hot standby): one active lane at a time.

The plant (the vehicle's actuator interface) applies the commands of the active lane only; a command
of the other lane is refused and counted, never applied. Lane A (the primary) is active at the start.
Time is injected (ns, CLOCK_MONOTONIC); the state machine reads no clock.

  silence of the active lane = now - (its last applied command, or the moment it became active)
  switch to the other lane when
      the silence exceeds `switch_ms` (default 20 ms), after the first `startup_grace_ms` of the run
      (default 1 s: the processes' own start-up, e.g. their telemetry drains importing rerun, is not
      judged; the plant's failsafe covers it), and
      the other lane is eligible: heard (any authentic frame) within `alive_ms` (default 500 ms:
      the lanes send HSV_LANE_STATUS at 50 Hz, so 25 in a row lost) and heard since it was last
      deposed, so a dead lane never gets the vehicle back and two dead lanes do not ping-pong
  a deposed lane that speaks again (a SIGSTOPped one that resumes, one behind a link outage that
  ends) is the standby: its commands are refused until the other one fails in turn

Why 20 ms: the takeover spec is the standby's first command applied within 50 ms of the primary's
last and the plant's own command failsafe holds at 50 ms; the standby answers the first sample that
says it is active within about one period, so 20 ms leaves 30 ms for a standby that is itself slow,
while a healthy primary under load (another process keeping a core busy) leaves gaps of a few ms
(`max_command_gap_ms` of the summary says how large on this machine).
Each switch is kept (step, lanes, silence, and the takeover gap: from the deposed lane's last applied
command to the new lane's first) and counted; the caller turns it into events and log lines.
"""
from __future__ import annotations

LANE_NAMES = "AB"


class LaneArbiter:
    """One active lane of `n_lanes` (1 or 2); see the module docstring."""

    def __init__(self, n_lanes: int = 2, switch_ms: float = 20.0, alive_ms: float = 500.0,
                 startup_grace_ms: float = 1000.0) -> None:
        if n_lanes not in (1, 2):
            raise ValueError("a plant arbitrates between 1 and 2 lanes")
        if not switch_ms > 0 or not alive_ms > 0 or not startup_grace_ms >= 0:
            raise ValueError("lane switch and alive times must be > 0")
        self.n = n_lanes
        self.switch_ns = int(switch_ms * 1e6)
        self.alive_ns = int(alive_ms * 1e6)
        self.grace_ns = int(startup_grace_ms * 1e6)
        self.active = 0
        self.active_since_ns = -1          # -1: not armed (no sample out yet)
        self.armed_ns = -1
        self.commanded_since_active = False
        self.last_applied_ns = [0] * n_lanes
        self.last_heard_ns = [0] * n_lanes
        self.deposed_ns = [0] * n_lanes
        self.applied = [0] * n_lanes
        self.refused = [0] * n_lanes
        self.max_gap_ns = [0] * n_lanes    # largest gap between two applied commands of a lane, while active
        self.switches: list[dict] = []     # bounded: the first 100
        self.n_switches = 0
        self._gap_from_ns = -1             # the deposed lane's last applied command (takeover gap pending)

    def arm(self, now_ns: int) -> None:
        """The first sample goes out: the active lane's silence is measured from now."""
        if self.active_since_ns < 0:
            self.active_since_ns = self.armed_ns = now_ns

    def heard(self, lane: int, now_ns: int) -> None:
        """An authentic frame of `lane` (any message)."""
        self.last_heard_ns[lane] = now_ns

    def command(self, lane: int, now_ns: int, step: int) -> bool:
        """A valid command of `lane`: True if it is to be applied (the lane is the active one)."""
        self.last_heard_ns[lane] = now_ns
        if lane != self.active:
            self.refused[lane] += 1
            return False
        last = self.last_applied_ns[lane]
        if self.commanded_since_active and now_ns - last > self.max_gap_ns[lane]:
            self.max_gap_ns[lane] = now_ns - last
        self.last_applied_ns[lane] = now_ns
        self.applied[lane] += 1
        if not self.commanded_since_active:
            self.commanded_since_active = True
            if self._gap_from_ns >= 0 and self.switches and self.switches[-1].get("to") == LANE_NAMES[lane]:
                sw = self.switches[-1]
                sw["takeover_gap_ms"] = (now_ns - self._gap_from_ns) / 1e6
                sw["first_command_step"] = step
            self._gap_from_ns = -1
        return True

    def eligible(self, lane: int, now_ns: int) -> bool:
        heard = self.last_heard_ns[lane]
        return heard > 0 and now_ns - heard <= self.alive_ns and heard > self.deposed_ns[lane]

    def silence_ns(self, now_ns: int) -> int:
        a = self.active
        ref = self.last_applied_ns[a] if self.commanded_since_active else self.active_since_ns
        return now_ns - ref

    def update(self, now_ns: int, step: int) -> bool:
        """Arbitrate at `now_ns` (before sample `step` goes out); True if the active lane changed."""
        if self.n == 1 or self.active_since_ns < 0:
            return False
        silence = self.silence_ns(now_ns)
        if silence <= self.switch_ns or now_ns - self.armed_ns < self.grace_ns:
            return False
        other = 1 - self.active
        if not self.eligible(other, now_ns):
            return False
        old = self.active
        self.deposed_ns[old] = now_ns
        self._gap_from_ns = self.last_applied_ns[old] if self.applied[old] else -1
        self.active, self.active_since_ns, self.commanded_since_active = other, now_ns, False
        self.n_switches += 1
        if len(self.switches) < 100:
            self.switches.append({"n": self.n_switches, "step": step, "from": LANE_NAMES[old],
                                  "to": LANE_NAMES[other], "silence_ms": silence / 1e6, "t_mono_ns": now_ns,
                                  "takeover_gap_ms": None, "first_command_step": None})
        return True

    def summary(self) -> dict:
        return {"lanes": self.n, "active_at_end": LANE_NAMES[self.active], "switch_ms": self.switch_ns / 1e6,
                "alive_ms": self.alive_ns / 1e6, "switch_overs": self.n_switches, "switches": self.switches,
                "commands_applied": dict(zip(LANE_NAMES, self.applied)),
                "commands_refused_not_active": dict(zip(LANE_NAMES, self.refused)),
                "max_command_gap_ms": {LANE_NAMES[i]: self.max_gap_ns[i] / 1e6 for i in range(self.n)}}
