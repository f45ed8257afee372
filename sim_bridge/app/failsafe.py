"""The plant's actuator-command failsafe (real-time mode), as HIL hardware would have it.

No valid actuator command for longer than `timeout_ms` (default 50 ms): HOLD the last command;
after a further `grace_ms` (default 200 ms) without one: TRIM (trim throttle and trim elevator of
the nominal vehicle). Any valid command returns to NORMAL at once. Time is injected (ns); the
state machine never reads a clock. Each transition is counted and timestamped for the summary.
"""
from __future__ import annotations

from fcs.law.records import PLANT_FAILSAFE_HOLD as FLAG_HOLD  # plant_flags bits of the ICD
from fcs.law.records import PLANT_FAILSAFE_TRIM as FLAG_TRIM

NORMAL, HOLD, TRIM = 0, 1, 2
STATE_NAMES = ("normal", "hold", "trim")


class CommandFailsafe:
    def __init__(self, timeout_ms: float = 50.0, grace_ms: float = 200.0) -> None:
        if timeout_ms <= 0 or grace_ms < 0:
            raise ValueError("failsafe timeout must be > 0 and grace >= 0")
        self.timeout_ns = int(timeout_ms * 1e6)
        self.grace_ns = int(grace_ms * 1e6)
        self.state = NORMAL
        self.last_valid_ns = -1
        self.entries = [0, 0, 0]     # transitions into each state
        self.transitions: list[tuple[int, str, str]] = []  # (t_ns, from, to), bounded
        self.first_entry_delay_ns = -1  # command silence when HOLD was first entered

    def arm(self, now_ns: int) -> None:
        """Start watching (the run starts): silence is measured from now."""
        self.last_valid_ns = now_ns

    def on_valid_command(self, now_ns: int) -> bool:
        """A valid command arrived; returns True if this ends a failsafe."""
        self.last_valid_ns = now_ns
        if self.state != NORMAL:
            self._go(NORMAL, now_ns)
            return True
        return False

    def update(self, now_ns: int) -> int:
        """The state for this tick."""
        if self.last_valid_ns < 0:
            return self.state
        silence = now_ns - self.last_valid_ns
        if self.state == NORMAL and silence > self.timeout_ns:
            if self.first_entry_delay_ns < 0:
                self.first_entry_delay_ns = silence
            self._go(HOLD, now_ns)
        if self.state == HOLD and silence > self.timeout_ns + self.grace_ns:
            self._go(TRIM, now_ns)
        return self.state

    def flags(self) -> int:
        return FLAG_HOLD if self.state == HOLD else (FLAG_TRIM if self.state == TRIM else 0)

    def _go(self, state: int, now_ns: int) -> None:
        if len(self.transitions) < 1000:
            self.transitions.append((now_ns, STATE_NAMES[self.state], STATE_NAMES[state]))
        self.state = state
        self.entries[state] += 1

    def summary(self) -> dict:
        return {"timeout_ms": self.timeout_ns / 1e6, "grace_ms": self.grace_ns / 1e6,
                "state": STATE_NAMES[self.state], "hold_entries": self.entries[HOLD],
                "trim_entries": self.entries[TRIM],
                "transitions": [{"t_mono_ns": t, "from": a, "to": b} for t, a, b in self.transitions[:50]],
                "first_entry_after_silence_ms": (self.first_entry_delay_ns / 1e6
                                                 if self.first_entry_delay_ns >= 0 else None)}
