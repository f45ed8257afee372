"""Warning events from the hot path: integer codes in a preallocated ring, plus a throttle.

The 1 kHz loop never logs. When something goes wrong it pushes one fixed-size record of
ints (code, tick, task_id, value_us, limit_us, suppressed) into `WarningRing`; a low-rate task
or another thread calls `drain()` and turns the records into log lines or telemetry.
Single producer (the loop) / single consumer (the drainer): the producer fills a slot and
then publishes it by bumping `_head`; under the GIL each int store is atomic.

`WarnThrottle` keeps a burst of overruns from becoming one event per tick: a level that
rises by `penalty` per problem and relaxes by one per good cycle. An event is let through
when the level is back to zero, or when `max_silence_ticks` have passed since the last one;
everything held back is counted and reported in the next event's `suppressed` field.
The perf counters always hold the exact totals; events are notifications.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fcs.runtime.event_ids import EXECUTIVE

# Event codes, in the executive's block (fcs.runtime.event_ids); a node may pass them on to telemetry.
EV_TASK_OVERRUN = EXECUTIVE.code(0)    # task_id ran value_us > its budget limit_us
EV_CYCLE_OVERRUN = EXECUTIVE.code(1)   # whole cycle took value_us > base period limit_us
EV_SLIP = EXECUTIVE.code(2)            # value = ticks skipped before this tick (limit unused)
EV_TASK_FAULT = EXECUTIVE.code(3)      # task_id raised; value = faults so far for that task
EV_TICK_REJECTED = EXECUTIVE.code(4)   # tick <= last tick run (value = last tick run)

EVENT_NAMES = {
    EV_TASK_OVERRUN: "task_overrun",
    EV_CYCLE_OVERRUN: "cycle_overrun",
    EV_SLIP: "slip",
    EV_TASK_FAULT: "task_fault",
    EV_TICK_REJECTED: "tick_rejected",
}

_FIELDS = 6  # code, tick, task_id, value, limit, suppressed


class Event(NamedTuple):
    """One drained event; value/limit are [us] for overruns, ticks for slips."""

    code: int
    tick: int
    task_id: int
    value: int
    limit: int
    suppressed: int

    @property
    def name(self) -> str:
        return EVENT_NAMES.get(self.code, f"code{self.code}")


class WarningRing:
    """The executive's warnings (overruns, slips, task faults, rejected ticks): fixed-capacity ring of
    int64 records (code, tick, task_id, value, limit, suppressed); a full ring drops the new one and counts it."""

    __slots__ = ("capacity", "buf", "_m", "_head", "_tail", "dropped", "pushed")

    def __init__(self, capacity: int = 256) -> None:
        if int(capacity) < 1:
            raise ValueError(f"WarningRing capacity must be >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.buf = np.zeros(self.capacity * _FIELDS, dtype=np.int64)
        self._m = memoryview(self.buf)
        self._head = 0   # written by the producer only
        self._tail = 0   # written by the consumer only
        self.dropped = 0
        self.pushed = 0

    def push(self, code: int, tick: int, task_id: int, value: int, limit: int,
             suppressed: int) -> bool:
        """Hot-path safe. Returns False (and counts a drop) when the ring is full."""
        head = self._head
        if head - self._tail >= self.capacity:
            self.dropped += 1
            return False
        m = self._m
        i = (head % self.capacity) * _FIELDS
        m[i] = code
        m[i + 1] = tick
        m[i + 2] = task_id
        m[i + 3] = value
        m[i + 4] = limit
        m[i + 5] = suppressed
        self.pushed += 1
        self._head = head + 1  # publish last
        return True

    def __len__(self) -> int:
        return self._head - self._tail

    def drain(self, max_events: int | None = None) -> list[Event]:
        """Take the pending events, oldest first (allocates: call off the hot path)."""
        head = self._head
        tail = self._tail
        if max_events is not None:
            head = min(head, tail + max_events)
        out = []
        for k in range(tail, head):
            i = (k % self.capacity) * _FIELDS
            out.append(Event(*(int(v) for v in self.buf[i:i + _FIELDS])))
        self._tail = head
        return out


class WarnThrottle:
    """Rate-limits one kind of warning; see the module docstring for the rule.

    penalty [cycles]: how much one problem raises the level; cap [cycles]: highest level;
    max_silence_ticks [ticks]: a persistent problem still yields one event per this many ticks.
    """

    __slots__ = ("penalty", "cap", "max_silence_ticks", "level", "suppressed", "_last_tick")

    def __init__(self, penalty: int = 100, cap: int = 10_000,
                 max_silence_ticks: int = 1000) -> None:
        if penalty < 1 or cap < penalty or max_silence_ticks < 1:
            raise ValueError("WarnThrottle needs penalty >= 1, cap >= penalty, "
                             "max_silence_ticks >= 1")
        self.penalty = int(penalty)
        self.cap = int(cap)
        self.max_silence_ticks = int(max_silence_ticks)
        self.level = 0
        self.suppressed = 0
        self._last_tick = None

    def admit(self, tick: int) -> int:
        """Note one problem at `tick`. Returns the suppressed count to report if an event
        should be emitted now (>= 0), else -1 (the problem is counted as suppressed)."""
        last = self._last_tick
        emit = self.level == 0 or last is None or tick - last >= self.max_silence_ticks
        level = self.level + self.penalty
        self.level = level if level < self.cap else self.cap
        if emit:
            self._last_tick = tick
            s = self.suppressed
            self.suppressed = 0
            return s
        self.suppressed += 1
        return -1

    def relax(self) -> None:
        """One good cycle: lower the level by one."""
        if self.level:
            self.level -= 1
