"""Event log: the hot path pushes (code, value) pairs; the drain process turns them into text.

Events become rerun `TextLog` rows at `/events` with a level. The hot path never formats a
string: `EventLogRing.push(code, value, t_sim_ns, t_wall_ns)` stores four numbers into
preallocated arrays, process-local or in shared memory (same single-producer/single-consumer
ordering argument and per-entry stamp as `fcs.runtime.telemetry.ring`; full ring -> dropped and
counted). Throttling (e.g. of overruns) is the caller's job.

The table is sent to the drain process when the recorder starts (pickled): formats must be
str templates or module-level functions (not lambdas, not functions of `__main__`), and codes
registered after start() are not seen by the drain.

`EventTable` maps a code to (level, format); each component's codes lie in its own block
(fcs.runtime.event_ids). The format is a `str.format` template that may use
`{value}` (the float) and `{ivalue}` (the value rounded to int), or a callable value -> str.
The lead extends the default table with `table.register(code, level, fmt)`.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fcs.runtime.event_ids import TELEMETRY
from fcs.runtime.telemetry.ring_storage import C_HEAD, C_TAIL, EventStorage, private_event_storage
from fcs.runtime.telemetry.spsc import SpscRing

# Levels understood by the rerun viewer's TextLog view.
LEVELS = ("TRACE", "DEBUG", "INFO", "WARN", "ERROR", "CRITICAL")

# Default event codes, in the telemetry block (fcs.runtime.event_ids: every component has its own).
EV_MODE_CHANGE = TELEMETRY.code(0)    # value: new mode number
EV_OVERRUN = TELEMETRY.code(1)        # value: compute time of the overrunning step [us]
EV_REJECT = TELEMETRY.code(2)         # value: reject reason code
EV_FAILSAFE = TELEMETRY.code(3)       # value: failsafe cause code
EV_SCENARIO_STEP = TELEMETRY.code(4)  # value: scenario step index
EV_SENSOR_LOSS = TELEMETRY.code(5)    # value: missing-sample count
EV_LINK_UP = TELEMETRY.code(6)        # value: unused
EV_LINK_DOWN = TELEMETRY.code(7)      # value: silence duration [ms]
EV_INFO = TELEMETRY.code(8)           # value: free number, generic note


@dataclass(frozen=True)
class EventSpec:
    level: str
    fmt: str | Callable[[float], str]


class EventTable:
    """code -> (level, format) table; `render(code, value)` -> (text, level)."""

    def __init__(self, entries: dict[int, tuple[str, str | Callable[[float], str]]] | None = None
                 ) -> None:
        self._specs: dict[int, EventSpec] = {}
        for code, (level, fmt) in (entries or {}).items():
            self.register(code, level, fmt)
        self.unknown_codes = 0    # events whose code was not in the table
        self.format_errors = 0    # events whose format raised

    def register(self, code: int, level: str, fmt: str | Callable[[float], str], *,
                 replace: bool = False) -> None:
        """Add (or with replace=True, change) the meaning of an event code."""
        if not isinstance(code, int) or isinstance(code, bool) or not 0 < code < 2**31:
            raise ValueError(f"event code must be an int in 1..2**31-1, got {code!r}")
        if level not in LEVELS:
            raise ValueError(f"event level must be one of {LEVELS}, got {level!r}")
        if not (isinstance(fmt, str) or callable(fmt)):
            raise ValueError(f"event format must be a str template or a callable, got {fmt!r}")
        if code in self._specs and not replace:
            raise ValueError(f"event code {code} is already registered "
                             f"({self._specs[code]}); pass replace=True to change it")
        self._specs[code] = EventSpec(level, fmt)

    def __contains__(self, code: object) -> bool:
        return code in self._specs

    def codes(self) -> tuple[int, ...]:
        """The registered codes, in ascending order."""
        return tuple(sorted(self._specs))

    def render(self, code: int, value: float) -> tuple[str, str]:
        """Text and level of one event; never raises (bad codes/formats are counted)."""
        spec = self._specs.get(code)
        if spec is None:
            self.unknown_codes += 1
            return f"unknown event code {code} (value={value:g})", "WARN"
        try:
            if isinstance(spec.fmt, str):
                ivalue = int(round(value)) if value == value and abs(value) < 2**62 else 0
                return spec.fmt.format(value=value, ivalue=ivalue), spec.level
            return str(spec.fmt(value)), spec.level
        except Exception as exc:  # a format bug must not kill the drain
            self.format_errors += 1
            return f"event {code} (value={value:g}) [format error: {exc!r}]", spec.level


def default_event_table() -> EventTable:
    """A fresh table with the default codes (mode, overrun, reject, failsafe, scenario, ...)."""
    return EventTable({
        EV_MODE_CHANGE: ("INFO", "mode change -> {ivalue}"),
        EV_OVERRUN: ("WARN", "control step overrun: compute {value:.0f} us"),
        EV_REJECT: ("WARN", "link frame rejected, reason {ivalue}"),
        EV_FAILSAFE: ("ERROR", "failsafe engaged, cause {ivalue}"),
        EV_SCENARIO_STEP: ("INFO", "scenario step {ivalue}"),
        EV_SENSOR_LOSS: ("ERROR", "sensor loss: {ivalue} samples missing"),
        EV_LINK_UP: ("INFO", "link up"),
        EV_LINK_DOWN: ("ERROR", "link down: silent for {value:.0f} ms"),
        EV_INFO: ("INFO", "note {value:g}"),
    })


class EventLogRing(SpscRing):
    """The event log's entries on their way to /events: SPSC ring of (code, value, t_sim_ns, t_wall_ns);
    push never blocks or allocates.

    Same storage rules as `fcs.runtime.telemetry.ring.TelemetryRing` (control words, per-event stamp,
    process-local or shared-memory storage, `bind` to move it; the index state is `SpscRing`'s).
    """

    def __init__(self, capacity: int = 1024, storage: EventStorage | None = None) -> None:
        if int(capacity) < 2:
            raise ValueError(f"event capacity must be >= 2, got {capacity}")
        super().__init__(capacity, storage)

    def _private_storage(self) -> EventStorage:
        return private_event_storage(self.capacity)

    def _check_fits(self, storage: EventStorage) -> None:
        if storage.capacity != self.capacity:
            raise ValueError(f"event storage of {storage.capacity} does not fit {self.capacity}")

    def _bind_slots(self, storage: EventStorage) -> None:
        self.code = storage.code
        self.value = storage.value
        self.t_sim_ns = storage.t_sim_ns
        self.t_wall_ns = storage.t_wall_ns

    def push(self, code: int, value: float, t_sim_ns: int, t_wall_ns: int) -> bool:
        """Record one event; False (and counted) when full or malformed."""
        head = self._head
        if head - self._tail_seen >= self.capacity and self._full(head):
            return False
        slot = head & self._mask
        try:
            self.code[slot] = code
            self.value[slot] = value
            self.t_sim_ns[slot] = t_sim_ns
            self.t_wall_ns[slot] = t_wall_ns
        except (ValueError, TypeError, OverflowError):
            return self._reject()
        head += 1
        self._seq_words[slot] = head
        self._head = head
        self._ctl[C_HEAD] = head  # publish last
        return True

    def drain(self, out_code: np.ndarray, out_value: np.ndarray, out_t_sim_ns: np.ndarray,
              out_t_wall_ns: np.ndarray) -> int:
        """Move up to len(out_code) events into preallocated arrays; return the count."""
        ctl = self._ctl
        head = ctl[C_HEAD]  # acquire: index before data
        tail = ctl[C_TAIL]
        n = min(head - tail, out_code.shape[0])
        consumed = n
        for k in range(n):  # events are rare: a plain loop is cheap and handles wrap-around
            slot = (tail + k) & self._mask
            out_code[k] = self.code[slot]
            out_value[k] = self.value[slot]
            out_t_sim_ns[k] = self.t_sim_ns[slot]
            out_t_wall_ns[k] = self.t_wall_ns[slot]
            if int(self._seq[slot]) != tail + k + 1:  # stamp guard (see fcs.runtime.telemetry.ring)
                n = k
                consumed = k + self._stamp_wrong(tail + k)
                break
        if consumed > 0:
            ctl[C_TAIL] = tail + consumed  # release only after copying out
        return n
