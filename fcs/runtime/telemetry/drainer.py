"""Rings -> rerun: the work of the drain process (never runs in the control process).

`RerunDrainer.drain_all()` empties the row ring and every event ring into one rerun
`RecordingStream`: one `send_columns` block per entity on two timelines (`sim_time` = sample
time, `wall_time` = wall clock), event codes rendered to `TextLog` rows through the
`EventTable`, and the drop counters as /telemetry/dropped_rows and /telemetry/dropped_events.
Errors are counted and reported (through `report`), never raised: a failing sink must not stop
the drain of the others.
"""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import rerun as rr

from fcs.runtime.telemetry.columns import ScalarBlockBuilder
from fcs.runtime.telemetry.events import EventLogRing, EventTable
from fcs.runtime.telemetry.ring import TelemetryRing
from fcs.runtime.telemetry.schema import (DROPPED_EVENTS_PATH, DROPPED_ROWS_PATH, EVENTS_PATH,
                                  TelemetrySchema)

_HEALTH_COLOR = (255, 80, 80)
_EVENT_DROP_COLOR = (255, 160, 60)


class _RowBlock:
    """Where one drain copies rows to: values [capacity, 1 + n_channels], times [ns]."""

    __slots__ = ("values", "t_sim_ns", "t_wall_ns")

    def __init__(self, capacity: int, width: int) -> None:
        self.values = np.zeros((capacity, width), dtype=np.float64)
        self.t_sim_ns = np.zeros(capacity, dtype=np.int64)
        self.t_wall_ns = np.zeros(capacity, dtype=np.int64)

    def fill(self, ring: TelemetryRing) -> int:
        return ring.drain(self.values, self.t_sim_ns, self.t_wall_ns)


class _EventBlock:
    """Where one drain copies events to: codes, values, times [ns] ([capacity] each)."""

    __slots__ = ("code", "value", "t_sim_ns", "t_wall_ns")

    def __init__(self, capacity: int) -> None:
        self.code = np.zeros(capacity, dtype=np.int32)
        self.value = np.zeros(capacity, dtype=np.float64)
        self.t_sim_ns = np.zeros(capacity, dtype=np.int64)
        self.t_wall_ns = np.zeros(capacity, dtype=np.int64)

    def fill(self, ring: EventLogRing) -> int:
        return ring.drain(self.code, self.value, self.t_sim_ns, self.t_wall_ns)


class RerunDrainer:
    """Consumer side of one recorder's rings, sending to `rec` (see module docstring)."""

    def __init__(self, rec: rr.RecordingStream, schema: TelemetrySchema, event_table: EventTable,
                 rows: TelemetryRing, events: list[EventLogRing],
                 report: Callable[[str], None]) -> None:
        self._rec = rec
        self.schema = schema
        self.event_table = event_table
        self._ring = rows
        self._event_rings = events
        self._report = report
        self._rows = _RowBlock(rows.capacity, 1 + len(schema))
        ecap = events[0].capacity if events else 1
        self._events = _EventBlock(ecap)
        self._builder = ScalarBlockBuilder(max(rows.capacity, ecap))
        self._entity_paths = (DROPPED_ROWS_PATH,) + schema.paths  # ring column order
        self.rows_sent = 0
        self.events_sent = 0
        self.send_errors = 0
        self.flush_failures = 0
        self._logged_row_drops = 0
        self._logged_event_drops = -1  # < 0: log the (zero) count once, so the series exists
        self.last_sent_t_sim_ns = 0

    # ---- counters ------------------------------------------------------------------------

    def row_drops(self) -> int:
        return self._ring.counts()[1]

    def event_drops(self) -> int:
        return sum(r.counts()[1] for r in self._event_rings)

    def pending(self) -> int:
        return self._ring.pending() + sum(r.pending() for r in self._event_rings)

    @property
    def rows_torn(self) -> int:
        return self._ring.torn

    @property
    def events_torn(self) -> int:
        return sum(r.torn for r in self._event_rings)

    def counts(self) -> dict[str, int]:
        """The drain's own counters, by their `shm_segment.DRAIN_WORDS` names."""
        table = self.event_table
        return {"rows_sent": self.rows_sent, "events_sent": self.events_sent,
                "send_errors": self.send_errors, "flush_failures": self.flush_failures,
                "unknown_codes": table.unknown_codes, "format_errors": table.format_errors,
                "rows_torn": self.rows_torn, "events_torn": self.events_torn}

    # ---- draining ------------------------------------------------------------------------

    def drain_all(self) -> None:
        """Send everything published so far (rows, events, a changed event-drop count)."""
        rows, events = self._rows, self._events
        while True:
            n = rows.fill(self._ring)
            if n:
                self._send_rows(n)
            if n < rows.values.shape[0]:
                break
        for ring in self._event_rings:
            while True:
                n = events.fill(ring)
                if n:
                    self._send_events(n)
                if n < events.code.shape[0]:
                    break
        drops = self.event_drops()
        if drops != self._logged_event_drops:
            self._send_scalar(DROPPED_EVENTS_PATH, float(drops), self.last_sent_t_sim_ns)
            self._logged_event_drops = drops

    def drain_final(self, max_rounds: int = 8) -> None:
        """Drain until the rings are empty (a row with a bad stamp needs two rounds)."""
        for _ in range(max_rounds):
            self.drain_all()
            if self.pending() <= 0:
                return

    def log_final_counts(self, t_end_ns: int) -> None:
        """After the last drain: make the final drop counts visible at t_end_ns (or later)."""
        t_end = max(self.last_sent_t_sim_ns, int(t_end_ns))
        row_drops = self.row_drops()
        if row_drops != self._logged_row_drops:
            self._send_scalar(DROPPED_ROWS_PATH, float(row_drops), t_end)
            self._logged_row_drops = row_drops
        event_drops = self.event_drops()
        if event_drops != self._logged_event_drops:
            self._send_scalar(DROPPED_EVENTS_PATH, float(event_drops), t_end)
            self._logged_event_drops = event_drops

    def flush(self, timeout_s: float) -> None:
        try:
            self._rec.flush(timeout_sec=timeout_s)
        except Exception as exc:
            self.flush_failures += 1
            self._report(f"rerun flush did not complete within {timeout_s} s "
                         f"(a live sink is not keeping up; the file sink is unaffected): {exc}")

    def log_static_styles(self) -> None:
        """Series names and colours, once per recording (static)."""
        rec = self._rec
        for ch in self.schema.channels:
            rec.log(ch.entity_path, rr.SeriesLines(colors=[ch.color], names=[ch.display_name]),
                    static=True)
        rec.log(DROPPED_ROWS_PATH, rr.SeriesLines(colors=[_HEALTH_COLOR],
                                                  names=["dropped rows [count]"]), static=True)
        rec.log(DROPPED_EVENTS_PATH, rr.SeriesLines(colors=[_EVENT_DROP_COLOR],
                                                    names=["dropped events [count]"]), static=True)

    # ---- sending -------------------------------------------------------------------------

    def _send_rows(self, n: int) -> None:
        block = self._rows
        index = self._builder.time_columns(block.t_sim_ns[:n], block.t_wall_ns[:n])
        columns = np.array(block.values[:n].T, dtype=np.float64, order="C", copy=True)
        for k, path in enumerate(self._entity_paths):
            self._send(path, index, [self._builder.scalar_column(columns[k])])
        self.rows_sent += n
        self.last_sent_t_sim_ns = int(block.t_sim_ns[n - 1])
        self._logged_row_drops = int(columns[0, n - 1])

    def _send_events(self, n: int) -> None:
        block = self._events
        texts, levels = [], []
        for k in range(n):
            text, level = self.event_table.render(int(block.code[k]), float(block.value[k]))
            texts.append(text)
            levels.append(level)
        index = self._builder.time_columns(block.t_sim_ns[:n], block.t_wall_ns[:n])
        self._send(EVENTS_PATH, index, rr.TextLog.columns(text=texts, level=levels))
        self.events_sent += n

    def _send_scalar(self, path: str, value: float, t_sim_ns: int) -> None:
        index = self._builder.time_columns(np.array([t_sim_ns]), np.array([time.time_ns()]))
        self._send(path, index, [self._builder.scalar_column(np.array([value]))])

    def _send(self, path: str, index, columns) -> None:
        try:
            self._rec.send_columns(path, indexes=index, columns=columns)
        except Exception as exc:
            self.send_errors += 1
            self._report(f"rerun send_columns failed for {path}: {exc}")
