"""TelemetryRecorder: hot-path rows and events in, rerun recording out, from a drain PROCESS.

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

The hot path (`push`, `push_event`) only writes into preallocated rings that live in a
`multiprocessing.shared_memory` block (`shm_segment.py`; ordering argument in `ring.py`): no
rerun call, no lock, no system call, no allocation; a full ring drops and counts.

start() creates the block and runs `python -m fcs.runtime.telemetry.drain_process` (a separate
interpreter, so rerun's work never holds this process's GIL). That process opens the sinks,
logs styles and blueprint, sends one `send_columns` block per entity every `drain_period_s`
(`drainer.py`) and flushes every `flush_period_s`. Its problems come back here (`problems`,
the summary, the "fcs.runtime.telemetry" logger), each once. close() sets the stop flag; the drain
process sends what is left plus the final drop counts, closes the .rrd (with footer) and
exits; close() waits (bounded), reads its counters and unlinks the block. If this process is
SIGKILLed, the drain process notices, does the same up to the last published row and unlinks
the block itself. If the drain process cannot start or dies, pushes go on unchanged (the
rings fill, then drop and count) and the problem is reported once.

Both processes of a run log into ONE recording: give them the same application_id and
recording_id; each writes its own .rrd (merge with `sim_bridge.tools.telemetry.merge.merge_rrd`).
"""
from __future__ import annotations

import dataclasses
import logging
import os
import threading
import time

from fcs.runtime.telemetry import shm_segment as S
from fcs.runtime.telemetry.drain_protocol import DrainConfig, encode_config
from fcs.runtime.telemetry.drain_supervisor import DrainSupervisor, ReadyInfo
from fcs.runtime.telemetry.events import EventLogRing, EventTable, default_event_table
from fcs.runtime.telemetry.ring import Decimator, TelemetryRing
from fcs.runtime.telemetry.schema import TelemetrySchema
from fcs.runtime.telemetry.sink import SinkConfig, check_rrd_target

log = logging.getLogger("fcs.runtime.telemetry")

_unclosed: list[S.TelemetrySegment] = []   # blocks whose views were still in use at close()


class TelemetryRecorder:
    """Records one process's telemetry into a shared rerun recording (see module docstring).

    telemetry_rate_hz: rows kept per second of simulated time (100 of a 1 kHz loop by
        default; 1000 keeps every step).
    ring_capacity / event_capacity: rows / events buffered between drains (rounded up to a
        power of two); overflow is dropped and counted, never blocks.
    drain_period_s / flush_period_s: drain wake-up and rerun flush periods [s].
    flush_timeout_s: bound of one periodic flush [s].
    event_table: rendering of event codes, sent to the drain process at start() (pickled:
        str templates or module-level functions).
    blueprint: True = dashboard built from `schema`; a `rrb.Blueprint` to send that one
        (e.g. built from both processes' schemas); False = none.
    yield_between_entities: kept for compatibility; no effect (the drain has its own GIL).
    """

    max_event_sources = 8     # event rings in shared memory, push_event's own included
    drain_nice = 19           # drain process nice = max(caller's, 0) + this (capped at 19: the
                              # lowest); never real-time; kept off the caller's CPUs when the caller
                              # is pinned (its ring holds 40 s of rows at 100 Hz: it may lag, not lose)
    start_timeout_s = 30.0    # bound on the drain's start-up (imports, sinks, viewer spawn)
    stall_after_s = 10.0      # no drain for this long while running: reported once

    def __init__(self, application_id: str, recording_id: str, schema: TelemetrySchema,
                 sinks: SinkConfig | None = None, *, telemetry_rate_hz: float = 100.0,
                 ring_capacity: int = 4096, event_capacity: int = 1024,
                 drain_period_s: float = 0.05, flush_period_s: float = 0.2,
                 flush_timeout_s: float = 0.05, event_table: EventTable | None = None,
                 blueprint=True, recording_name: str | None = None,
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
        sinks = sinks if sinks is not None else SinkConfig()
        self._config = DrainConfig(   # the drain's configuration; start() adds the block
            application_id=application_id, recording_id=recording_id,
            recording_name=recording_name, schema=schema, sinks=sinks, blueprint=blueprint,
            event_table=event_table if event_table is not None else default_event_table(),
            drain_period_s=float(drain_period_s), flush_period_s=float(flush_period_s),
            flush_timeout_s=float(flush_timeout_s))

        self._decimator = Decimator(telemetry_rate_hz)
        self._ring = TelemetryRing(len(schema), ring_capacity)   # process-local until start()
        self._events = EventLogRing(event_capacity)
        self._event_rings: tuple[EventLogRing, ...] = (self._events,)  # one per producer thread

        self._enabled = False          # read by the hot path
        self._started = False
        self._closed = False
        self._live = False             # the drain process opened at least one sink
        self._segment: S.TelemetrySegment | None = None
        self._drain: DrainSupervisor | None = None
        self._ready = ReadyInfo(enabled=False)   # the drain process's "ready" answer (none yet)
        self._final: dict[str, int] | None = None
        self._problem_lock = threading.Lock()
        self.problems: list[str] = []
        self.shm_name: str | None = None    # name of the shared-memory block (/dev/shm/...)

    @property
    def schema(self) -> TelemetrySchema:
        return self._config.schema

    @property
    def event_table(self) -> EventTable:
        """Rendering of event codes (register codes before start(): the drain gets a copy)."""
        return self._config.event_table

    @property
    def serve_uri(self) -> str | None:
        """URI of the gRPC server the drain process serves (--serve), else None."""
        return self._ready.serve_uri

    @property
    def viewer_pid(self) -> int | None:
        """pid of the viewer the drain process spawned (--viewer), else None."""
        return self._ready.viewer_pid

    @property
    def drain_scheduling(self) -> str:
        """Policy, nice and CPUs the drain process runs with ("" before it answered)."""
        return self._ready.scheduling

    @property
    def drain_pid(self) -> int | None:
        """pid of the drain process (None if none was started)."""
        return self._drain.pid if self._drain is not None else None

    # ---- lifecycle -----------------------------------------------------------------------

    def start(self) -> "TelemetryRecorder":
        """Create the shared rings and start the drain process (waits for its sinks)."""
        if self._started:
            raise RuntimeError("TelemetryRecorder.start() called twice")
        self._started = True
        cfg = self._config
        if not cfg.sinks.enabled:
            return self
        check_rrd_target(cfg.sinks)
        layout = S.SegmentLayout(len(cfg.schema), self._ring.capacity, self._events.capacity,
                                 self.max_event_sources)
        try:
            seg = S.TelemetrySegment.create(layout)
        except S.SegmentError as exc:
            self._report(f"telemetry disabled: {exc}")
            return self
        try:
            frame = encode_config(dataclasses.replace(cfg, shm_name=seg.name, layout=layout,
                                                      parent_pid=os.getpid()))
        except ValueError:
            seg.unlink()
            seg.close()
            raise
        self._segment, self.shm_name = seg, seg.name
        self._ring.bind(seg.rows)
        for k, ring in enumerate(self._event_rings):
            ring.bind(seg.events[k])
        self._drain = DrainSupervisor(self._report)
        try:
            ready = self._drain.start(frame, self.start_timeout_s, self.drain_nice)
        except Exception:
            self._release_segment()
            raise
        if ready is None:            # could not start: the rings fill, then drop and count
            self._enabled = True
            return self
        self._ready = ready
        for problem in ready.problems:
            self._report(problem)
        if not ready.enabled:
            self._report("telemetry disabled: none of the requested sinks could be opened")
            self._drain.wait(5.0) or self._drain.kill()
            self._release_segment()
            return self
        self._live = True
        self._enabled = True
        return self

    def close(self, timeout_s: float = 5.0) -> dict:
        """Stop the drain process after it sent what is left; return the summary.

        Idempotent. Call it from the SIGINT/SIGTERM path; rows pushed afterwards are ignored.
        Waits at most timeout_s for the drain, then kills it (reported).
        """
        if self._closed:
            return self.summary()
        self._closed = True
        self._enabled = False
        seg, drain = self._segment, self._drain
        if seg is None:
            return self.summary()
        h = seg.header
        h[S.H_LAST_T_SIM_NS] = self._last_offered_t_sim_ns()
        h[S.H_CLOSE_TIMEOUT_MS] = max(1, int(timeout_s * 1e3))
        h[S.H_STOP] = 1
        if drain is not None and drain.pid is not None:
            drain.request_stop()
            if not drain.wait(timeout_s):
                self._report(f"telemetry drain process did not finish within {timeout_s} s; "
                             "killed it (the recording may lack its last rows)")
                drain.kill()
        self._release_segment()
        return self.summary()

    def _last_offered_t_sim_ns(self) -> int:
        """Last sample time offered to push()/due() [ns] (0 if none): the decimator keeps it,
        so the hot path stores nothing extra for the final drop counts."""
        last = self._decimator.last_offered_ns
        return int(last) if last is not None else 0

    def __enter__(self) -> "TelemetryRecorder":
        return self.start() if not self._started else self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def _release_segment(self) -> None:
        """Keep the final counters, move the rings off shared memory, unlink and unmap it."""
        seg = self._segment
        if seg is None:
            return
        self._final = self._read_stats()
        self._ring.detach()   # slots and counters copied: the summary still reads them
        for ring in self._event_rings:
            ring.detach()
        self._segment = None
        seg.unlink()
        for old in [seg] + _unclosed:
            if old.close():
                if old in _unclosed:
                    _unclosed.remove(old)
            elif old not in _unclosed:
                _unclosed.append(old)

    # ---- hot path ------------------------------------------------------------------------

    def push(self, t_sim_ns: int, t_wall_ns: int, values) -> bool:
        """Offer one row (simulated time [ns], wall clock [ns], values in schema order).

        True if stored; False if decimated away, telemetry off, ring full or row malformed.
        """
        if not self._enabled:
            return False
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

    def new_event_source(self) -> EventLogRing:
        """An extra event ring for ANOTHER producer thread (each ring has one producer).

        The control thread uses `push_event`; e.g. a link receive thread takes its own source
        and calls `source.push(code, value, t_sim_ns, t_wall_ns)`. Drained like the first.
        At most `max_event_sources` rings per recorder (RuntimeError beyond).
        """
        k = len(self._event_rings)
        if k >= self.max_event_sources:
            raise RuntimeError(f"at most {self.max_event_sources} event sources per recorder "
                               "(TelemetryRecorder.max_event_sources)")
        ring = EventLogRing(self._events.capacity)
        if self._segment is not None:
            ring.bind(self._segment.events[k])
        self._event_rings = self._event_rings + (ring,)
        return ring

    def _event_counts(self) -> tuple[int, int, int]:
        """(pushed, dropped, rejected) summed over all event rings."""
        rings = self._event_rings
        return (sum(r.pushed for r in rings), sum(r.dropped for r in rings),
                sum(r.rejected for r in rings))

    @property
    def enabled(self) -> bool:
        return self._enabled

    # ---- reporting -----------------------------------------------------------------------

    def _read_stats(self) -> dict[str, int]:
        if self._final is not None:
            return self._final
        seg = self._segment
        h = seg.header if seg is not None else None
        try:
            return {key: h[index] for key, index in S.DRAIN_WORDS.items()}
        except TypeError:  # no block (never started, or close() released it meanwhile)
            return self._final or {key: 0 for key in S.DRAIN_WORDS}

    def _check_stall(self, stats: dict[str, int]) -> None:
        drain = self._drain
        if not self._live or self._closed or drain is None or not drain.alive:
            return
        age_s = (time.monotonic_ns() - stats["heartbeat_ns"]) * 1e-9
        if age_s > max(self.stall_after_s, 20 * self._config.drain_period_s):
            self._report(f"telemetry drain process (pid {drain.pid}) stalled: no drain for more "
                         f"than {self.stall_after_s:.0f} s (the rings fill, then drop)")

    def summary(self) -> dict:
        """Counters of this recorder (safe to call any time, from any thread)."""
        events_pushed, events_dropped, events_rejected = self._event_counts()
        stats = self._read_stats()
        self._check_stall(stats)
        drain = self._drain
        return {
            "enabled": self._live,
            "sinks": list(self._ready.sinks),
            "serve_uri": self.serve_uri,
            "telemetry_rate_hz": 1e9 / self._decimator.period_ns,
            "rows_pushed": self._ring.pushed,
            "rows_sent": stats["rows_sent"],
            "rows_dropped": self._ring.dropped,
            "rows_rejected": self._ring.rejected,
            "events_pushed": events_pushed,
            "events_sent": stats["events_sent"],
            "events_dropped": events_dropped,
            "events_rejected": events_rejected,
            "unknown_event_codes": stats["unknown_codes"],
            "event_format_errors": stats["format_errors"],
            "drains": stats["drains"],
            "max_drain_ms": stats["max_drain_ns"] * 1e-6,
            "send_errors": stats["send_errors"],
            "flush_failures": stats["flush_failures"],
            "problems": list(self.problems),
            # drain-process figures (added with the move out of the control process)
            "rows_torn": stats["rows_torn"],
            "events_torn": stats["events_torn"],
            "drain_pid": self.drain_pid,
            "drain_exit_code": drain.returncode if drain is not None else None,
            "drain_cpu_s": stats["cpu_ns"] * 1e-9,
            "drain_scheduling": self.drain_scheduling,
        }

    def _report(self, problem: str) -> None:
        with self._problem_lock:
            if problem in self.problems:
                return
            self.problems.append(problem)
        log.warning("%s", problem)
