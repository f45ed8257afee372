"""TelemetryRecorder: hot-path rows and events in, rerun recording out, from a drain thread.

    rec = TelemetryRecorder("hsv-hil", run_id, schema, SinkConfig(rrd_path="logs/fcs.rrd"))
    rec.start()
    row = schema.new_row(); k_h = schema.index("/vehicle/state/h_ft")
    ... every control step (1 kHz):
        if rec.due(t_sim_ns):                            # decimated to telemetry_rate_hz
            row[k_h] = h_ft
            rec.push(t_sim_ns, time.time_ns(), row)
        rec.push_event(EV_MODE_CHANGE, 1.0, t_sim_ns, t_wall_ns)   # when something happens
    ... on exit / SIGINT / SIGTERM:
        summary = rec.close()

The hot path (`push`, `push_event`) only touches the preallocated rings (see `ring.py`): it
never calls rerun, never blocks, and drops-and-counts when a ring is full. The drain thread
wakes every `drain_period_s`, sends one `send_columns` block per entity on two timelines
(`sim_time` = sample time, `wall_time` = wall clock) and yields the GIL between entities so the
control thread waits at most one entity's send. It flushes every `flush_period_s`, so a process
killed with SIGKILL leaves an .rrd readable up to a fraction of a second before the kill
(rerun's file sink also writes each chunk as it arrives).

Both processes of a run log into ONE recording: give them the same application_id and
recording_id; each writes its own .rrd (merge with `fcs.telemetry.merge.merge_rrd`).
"""
from __future__ import annotations

import logging
import threading
import time

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from fcs.telemetry.blueprint import build_blueprint
from fcs.telemetry.columns import ScalarBlockBuilder
from fcs.telemetry.events import EventRing, EventTable, default_event_table
from fcs.telemetry.ring import Decimator, TelemetryRing
from fcs.telemetry.schema import (DROPPED_EVENTS_PATH, DROPPED_ROWS_PATH, EVENTS_PATH,
                                  TelemetrySchema)
from fcs.telemetry.sink import SinkConfig, open_sinks

log = logging.getLogger("fcs.telemetry")

_HEALTH_COLOR = (255, 80, 80)


class TelemetryRecorder:
    """Records one process's telemetry into a shared rerun recording (see module docstring).

    telemetry_rate_hz: rows kept per second of simulated time (100 of a 1 kHz loop by
        default; 1000 keeps every step).
    ring_capacity / event_capacity: rows / events buffered between drains (rounded up to a
        power of two); overflow is dropped and counted, never blocks.
    drain_period_s / flush_period_s: drain-thread wake-up and rerun flush periods [s].
    blueprint: True = dashboard built from `schema`; a `rrb.Blueprint` to send that one
        (e.g. built from both processes' schemas); False = none.
    """

    def __init__(self, application_id: str, recording_id: str, schema: TelemetrySchema,
                 sinks: SinkConfig | None = None, *, telemetry_rate_hz: float = 100.0,
                 ring_capacity: int = 4096, event_capacity: int = 1024,
                 drain_period_s: float = 0.05, flush_period_s: float = 0.2,
                 flush_timeout_s: float = 0.05, event_table: EventTable | None = None,
                 blueprint: rrb.Blueprint | bool = True, recording_name: str | None = None,
                 yield_between_entities: bool = True) -> None:
        for name, value in (("application_id", application_id), ("recording_id", recording_id)):
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"{name} must be a non-empty string, got {value!r}")
        if not isinstance(schema, TelemetrySchema):
            raise TypeError(f"schema must be a TelemetrySchema, got {type(schema).__name__}")
        for name, value in (("drain_period_s", drain_period_s), ("flush_period_s", flush_period_s),
                            ("flush_timeout_s", flush_timeout_s)):
            if not float(value) > 0.0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        self.application_id = application_id
        self.recording_id = recording_id
        self.schema = schema
        self.sink_config = sinks if sinks is not None else SinkConfig()
        self.drain_period_s = float(drain_period_s)
        self.flush_period_s = float(flush_period_s)
        self.flush_timeout_s = float(flush_timeout_s)
        self.event_table = event_table if event_table is not None else default_event_table()
        self._blueprint = blueprint
        self._recording_name = recording_name
        self._yield = bool(yield_between_entities)

        self._decimator = Decimator(telemetry_rate_hz)
        self._ring = TelemetryRing(len(schema), ring_capacity)
        self._events = EventRing(event_capacity)
        self._event_rings: tuple[EventRing, ...] = (self._events,)  # one per producer thread
        cap = self._ring.capacity
        self._blk_values = np.zeros((cap, 1 + len(schema)), dtype=np.float64)
        self._blk_t_sim = np.zeros(cap, dtype=np.int64)
        self._blk_t_wall = np.zeros(cap, dtype=np.int64)
        ecap = self._events.capacity
        self._ev_code = np.zeros(ecap, dtype=np.int32)
        self._ev_value = np.zeros(ecap, dtype=np.float64)
        self._ev_t_sim = np.zeros(ecap, dtype=np.int64)
        self._ev_t_wall = np.zeros(ecap, dtype=np.int64)
        self._builder = ScalarBlockBuilder(max(cap, ecap))
        self._entity_paths = (DROPPED_ROWS_PATH,) + schema.paths  # ring column order

        self._enabled = False          # read by the hot path
        self._started = False
        self._closed = False
        self._last_t_sim_ns = 0        # last sample offered to push() [ns]
        self._rec: rr.RecordingStream | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.problems: list[str] = []
        self._sink_names: list[str] = []
        self.serve_uri: str | None = None
        self.viewer_pid: int | None = None
        self._rows_sent = 0
        self._events_sent = 0
        self._drains = 0
        self._send_errors = 0
        self._flush_failures = 0
        self._max_drain_s = 0.0
        self._logged_row_drops = 0
        self._logged_event_drops = -1  # < 0: log the (zero) count once, so the series exists
        self._last_sent_t_sim_ns = 0

    # ---- lifecycle -----------------------------------------------------------------------

    def start(self) -> "TelemetryRecorder":
        """Open the sinks, log static styles and the blueprint, start the drain thread."""
        if self._started:
            raise RuntimeError("TelemetryRecorder.start() called twice")
        self._started = True
        if not self.sink_config.enabled:
            return self
        opened = open_sinks(self.sink_config)
        self._sink_names = opened.names
        self.serve_uri = opened.serve_uri
        self.viewer_pid = opened.viewer_pid
        for problem in opened.problems:
            self._report(problem)
        if not opened.sinks:
            self._report("telemetry disabled: none of the requested sinks could be opened")
            return self
        rec = rr.RecordingStream(self.application_id, recording_id=self.recording_id)
        rec.set_sinks(*opened.sinks)
        if self._recording_name:
            rec.send_recording_name(self._recording_name)
        self._rec = rec
        self._log_static_styles()
        if self._blueprint is not False:
            blueprint = (build_blueprint(self.schema) if self._blueprint is True
                         else self._blueprint)
            rec.send_blueprint(blueprint, make_active=True, make_default=True)
        self._thread = threading.Thread(target=self._run, name="telemetry-drain", daemon=True)
        self._enabled = True
        self._thread.start()
        return self

    def close(self, timeout_s: float = 5.0) -> dict:
        """Stop the drain thread, send what is left, flush and close the sinks; return summary.

        Idempotent. Call it from the SIGINT/SIGTERM path; rows pushed afterwards are ignored.
        """
        if self._closed:
            return self.summary()
        self._closed = True
        self._enabled = False
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                self._report(f"telemetry drain thread did not stop within {timeout_s} s")
                return self.summary()
        if self._rec is not None:
            self._log_final_counts()
            try:
                self._rec.flush(timeout_sec=timeout_s)
            except Exception as exc:
                self._report(f"final telemetry flush incomplete: {exc}")
            self._rec.disconnect()
        return self.summary()

    def __enter__(self) -> "TelemetryRecorder":
        return self.start() if not self._started else self

    def __exit__(self, *exc_info) -> None:
        self.close()

    # ---- hot path ------------------------------------------------------------------------

    def push(self, t_sim_ns: int, t_wall_ns: int, values) -> bool:
        """Offer one row (simulated time [ns], wall clock [ns], values in schema order).

        True if stored; False if decimated away, telemetry off, ring full or row malformed.
        """
        if not self._enabled:
            return False
        self._last_t_sim_ns = t_sim_ns
        if not self._decimator.due(t_sim_ns):
            return False
        return self._ring.push(t_sim_ns, t_wall_ns, values)

    def due(self, t_sim_ns: int) -> bool:
        """True if a row at t_sim_ns would be kept: lets the caller skip filling the row.

        `push` for the same t_sim_ns after a True answer is kept (the check is idempotent).
        """
        return self._enabled and self._decimator.due(t_sim_ns)

    def push_event(self, code: int, value: float, t_sim_ns: int, t_wall_ns: int) -> bool:
        """Record an event code + value (rendered later through `event_table`)."""
        if not self._enabled:
            return False
        return self._events.push(code, value, t_sim_ns, t_wall_ns)

    def new_event_source(self) -> EventRing:
        """An extra event ring for ANOTHER producer thread (each ring has one producer).

        The control thread uses `push_event`; e.g. a link receive thread takes its own source
        and calls `source.push(code, value, t_sim_ns, t_wall_ns)`. Drained like the first.
        """
        ring = EventRing(self._events.capacity)
        self._event_rings = self._event_rings + (ring,)
        return ring

    def _event_counts(self) -> tuple[int, int, int]:
        """(pushed, dropped, rejected) summed over all event rings."""
        rings = self._event_rings
        return (sum(r._head for r in rings), sum(r.dropped for r in rings),
                sum(r.rejected for r in rings))

    @property
    def enabled(self) -> bool:
        return self._enabled

    # ---- reporting -----------------------------------------------------------------------

    def summary(self) -> dict:
        """Counters of this recorder (safe to call any time, from any thread)."""
        events_pushed, events_dropped, events_rejected = self._event_counts()
        return {
            "enabled": self._rec is not None,
            "sinks": list(self._sink_names),
            "serve_uri": self.serve_uri,
            "telemetry_rate_hz": 1e9 / self._decimator.period_ns,
            "rows_pushed": self._ring.pushed,
            "rows_sent": self._rows_sent,
            "rows_dropped": self._ring.dropped,
            "rows_rejected": self._ring.rejected,
            "events_pushed": events_pushed,
            "events_sent": self._events_sent,
            "events_dropped": events_dropped,
            "events_rejected": events_rejected,
            "unknown_event_codes": self.event_table.unknown_codes,
            "event_format_errors": self.event_table.format_errors,
            "drains": self._drains,
            "max_drain_ms": self._max_drain_s * 1e3,
            "send_errors": self._send_errors,
            "flush_failures": self._flush_failures,
            "problems": list(self.problems),
        }

    def _report(self, problem: str) -> None:
        if problem not in self.problems:
            self.problems.append(problem)
            log.warning("%s", problem)

    # ---- drain thread --------------------------------------------------------------------

    def _run(self) -> None:
        try:
            next_flush = time.monotonic() + self.flush_period_s
            while True:
                stopping = self._stop.wait(self.drain_period_s)
                t0 = time.monotonic()
                self._drain_all()
                now = time.monotonic()
                self._max_drain_s = max(self._max_drain_s, now - t0)
                self._drains += 1
                if stopping or now >= next_flush:
                    self._flush()
                    next_flush = now + self.flush_period_s
                if stopping:
                    return
        except Exception as exc:  # never take the process down; the rings will just fill
            self._report(f"telemetry drain thread stopped: {exc!r}")

    def _drain_all(self) -> None:
        cap = self._blk_values.shape[0]
        while True:
            n = self._ring.drain(self._blk_values, self._blk_t_sim, self._blk_t_wall)
            if n:
                self._send_rows(n)
            if n < cap:
                break
        for ring in self._event_rings:
            while True:
                n = ring.drain(self._ev_code, self._ev_value, self._ev_t_sim, self._ev_t_wall)
                if n:
                    self._send_events(n)
                if n < self._ev_code.shape[0]:
                    break
        drops = self._event_counts()[1]
        if drops != self._logged_event_drops:
            self._send_scalar(DROPPED_EVENTS_PATH, float(drops), self._last_sent_t_sim_ns)
            self._logged_event_drops = drops

    def _send_rows(self, n: int) -> None:
        index = self._builder.time_columns(self._blk_t_sim[:n], self._blk_t_wall[:n])
        columns = np.array(self._blk_values[:n].T, dtype=np.float64, order="C", copy=True)
        for k, path in enumerate(self._entity_paths):
            self._send(path, index, [self._builder.scalar_column(columns[k])])
            if self._yield:
                time.sleep(0)  # hand the GIL to the control thread between entities
        self._rows_sent += n
        self._last_sent_t_sim_ns = int(self._blk_t_sim[n - 1])
        self._logged_row_drops = int(columns[0, n - 1])

    def _send_events(self, n: int) -> None:
        texts, levels = [], []
        for k in range(n):
            text, level = self.event_table.render(int(self._ev_code[k]), float(self._ev_value[k]))
            texts.append(text)
            levels.append(level)
        index = self._builder.time_columns(self._ev_t_sim[:n], self._ev_t_wall[:n])
        self._send(EVENTS_PATH, index, rr.TextLog.columns(text=texts, level=levels))
        self._events_sent += n

    def _send_scalar(self, path: str, value: float, t_sim_ns: int) -> None:
        index = self._builder.time_columns(np.array([t_sim_ns]), np.array([time.time_ns()]))
        self._send(path, index, [self._builder.scalar_column(np.array([value]))])

    def _send(self, path: str, index, columns) -> None:
        try:
            self._rec.send_columns(path, indexes=index, columns=columns)
        except Exception as exc:
            self._send_errors += 1
            self._report(f"rerun send_columns failed for {path}: {exc}")

    def _flush(self) -> None:
        try:
            self._rec.flush(timeout_sec=self.flush_timeout_s)
        except Exception as exc:
            self._flush_failures += 1
            self._report(f"rerun flush did not complete within {self.flush_timeout_s} s "
                         f"(a live sink is not keeping up; the file sink is unaffected): {exc}")

    def _log_final_counts(self) -> None:
        """After the thread stopped: make the final drop counts visible in the recording."""
        t_end = max(self._last_sent_t_sim_ns, int(self._last_t_sim_ns))
        if self._ring.dropped != self._logged_row_drops:
            self._send_scalar(DROPPED_ROWS_PATH, float(self._ring.dropped), t_end)
            self._logged_row_drops = self._ring.dropped
        event_drops = self._event_counts()[1]
        if event_drops != self._logged_event_drops:
            self._send_scalar(DROPPED_EVENTS_PATH, float(event_drops), t_end)
            self._logged_event_drops = event_drops

    def _log_static_styles(self) -> None:
        rec = self._rec
        for ch in self.schema.channels:
            rec.log(ch.entity_path, rr.SeriesLines(colors=[ch.color], names=[ch.display_name]),
                    static=True)
        rec.log(DROPPED_ROWS_PATH, rr.SeriesLines(colors=[_HEALTH_COLOR],
                                                  names=["dropped rows [count]"]), static=True)
        rec.log(DROPPED_EVENTS_PATH, rr.SeriesLines(colors=[(255, 160, 60)],
                                                    names=["dropped events [count]"]), static=True)
