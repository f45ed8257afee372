"""The drain process's work, once its scheduling is set: attach, open, drain, finish.

`run(cfg, status, term, scheduling)` is called by `drain_process.main` after `isolate()` (this
module loads numpy and rerun, which start threads; see `drain_process`). Steps:

  1. attach the recorder's shared-memory block and put a ring over each of its parts;
  2. open the sinks (all of SinkConfig), say "ready" (or "fatal", or "ready" disabled);
  3. start the recording: recording name, static styles, blueprint;
  4. every `drain_period_s` send what the rings hold, every `flush_period_s` flush, until the
     parent sets the stop flag, closes the pipe or dies, or SIGTERM arrives;
  5. final drain, final drop counts, flush, close the sinks (the .rrd gets its footer); when
     orphaned (or SIGTERMed), unlink the block (nobody else will);
  6. move the rings off the block and unmap it (also on any error).
Counters go to the block's header after every drain (`shm_segment.DRAIN_WORDS`).
"""
from __future__ import annotations

import os
import select
import time

import rerun as rr

from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_OK
from fcs.runtime.telemetry import shm_segment as S
from fcs.runtime.telemetry.blueprint import build_blueprint
from fcs.runtime.telemetry.drain_protocol import STDIN_FD, DrainConfig, StatusWriter
from fcs.runtime.telemetry.drainer import RerunDrainer
from fcs.runtime.telemetry.events import EventLogRing
from fcs.runtime.telemetry.ring import TelemetryRing
from fcs.runtime.telemetry.sink import OpenedSinks, TelemetrySinkError, open_sinks

PARENT_DEATH_FLUSH_S = 5.0   # final flush budget when nobody waits for us


class ParentWatch:
    """Sleeps up to a timeout; wakes early when the parent closes our stdin or dies."""

    def __init__(self, fd: int, parent_pid: int) -> None:
        self._fd = fd
        self._parent_pid = parent_pid
        self.eof = False

    def wait(self, timeout_s: float) -> bool:
        """True if the parent is gone or has closed the pipe."""
        if self.eof:
            time.sleep(timeout_s)
            return True
        readable, _, _ = select.select([self._fd], [], [], timeout_s)
        if readable and not os.read(self._fd, 4096):
            self.eof = True
        return self.eof or os.getppid() != self._parent_pid


class DrainTiming:
    """How many drains ran and the longest one [ns]."""

    __slots__ = ("drains", "max_ns")

    def __init__(self) -> None:
        self.drains = 0
        self.max_ns = 0

    def timed_drain(self, drainer: RerunDrainer) -> None:
        t0 = time.monotonic_ns()
        drainer.drain_all()
        self.drains += 1
        self.max_ns = max(self.max_ns, time.monotonic_ns() - t0)


def publish(header, drainer: RerunDrainer, timing: DrainTiming) -> None:
    """Write the drain's counters into the block's header (heartbeat last)."""
    figures = drainer.counts()
    figures.update(drains=timing.drains, max_drain_ns=timing.max_ns,
                   cpu_ns=time.process_time_ns(), heartbeat_ns=time.monotonic_ns())
    for key, index in S.DRAIN_WORDS.items():
        header[index] = figures[key]


def run(cfg: DrainConfig, status: StatusWriter, term: dict, scheduling: str) -> int:
    """Attach, open sinks, drain until told or orphaned; returns the exit code."""
    try:
        seg = S.TelemetrySegment.attach(cfg.shm_name, cfg.layout)
    except S.SegmentError as exc:
        status.send("fatal", category="internal", message=str(exc))
        return EXIT_BAD_INPUT
    lay = cfg.layout
    rows = TelemetryRing(lay.n_channels, lay.row_capacity, storage=seg.rows)
    events = [EventLogRing(lay.event_capacity, storage) for storage in seg.events]
    rec = None
    try:
        try:
            opened = open_sinks(cfg.sinks)
        except TelemetrySinkError as exc:
            status.send("fatal", category="sink", message=str(exc))
            return EXIT_BAD_INPUT
        ready = _ready_fields(opened, scheduling)
        if not opened.sinks:
            status.send("ready", enabled=False, **ready)
            return EXIT_OK
        rec = _start_recording(cfg, opened)
        drainer = RerunDrainer(rec, cfg.schema, cfg.event_table, rows, events, status.problem)
        _send_static(cfg, rec, drainer)
        timing = DrainTiming()
        seg.header[S.H_STATE] = S.STATE_RUNNING
        publish(seg.header, drainer, timing)
        status.send("ready", enabled=True, **ready)
        _drain_until_stopped(cfg, seg.header, drainer, timing, term)
        requested = _send_rest(seg.header, drainer)
        rec.disconnect()   # closes the sinks: the .rrd gets its footer
        rec = None
        publish(seg.header, drainer, timing)
        seg.header[S.H_STATE] = S.STATE_FINISHED
        # Orphaned (or SIGTERMed): nobody else will remove the block.
        unlinked = seg.unlink() if not requested else False
        status.send("final", unlinked=unlinked)
        return EXIT_OK
    finally:
        if rec is not None:
            try:
                rec.disconnect()
            except Exception:
                pass
        _detach(seg, rows, events)


def _ready_fields(opened: OpenedSinks, scheduling: str) -> dict:
    """The "ready" message's fields (drain_protocol)."""
    return dict(sinks=opened.names, serve_uri=opened.serve_uri, viewer_pid=opened.viewer_pid,
                problems=opened.problems, pid=os.getpid(), scheduling=scheduling)


def _start_recording(cfg: DrainConfig, opened: OpenedSinks) -> rr.RecordingStream:
    rec = rr.RecordingStream(cfg.application_id, recording_id=cfg.recording_id)
    rec.set_sinks(*opened.sinks)
    if cfg.recording_name:
        rec.send_recording_name(cfg.recording_name)
    return rec


def _send_static(cfg: DrainConfig, rec: rr.RecordingStream, drainer: RerunDrainer) -> None:
    """Series styles, then the blueprint (built here from the schema, given, or none)."""
    drainer.log_static_styles()
    if cfg.blueprint is not False:
        blueprint = build_blueprint(cfg.schema) if cfg.blueprint is True else cfg.blueprint
        rec.send_blueprint(blueprint, make_active=True, make_default=True)


def _drain_until_stopped(cfg: DrainConfig, header, drainer: RerunDrainer, timing: DrainTiming,
                         term: dict) -> None:
    """Drain every drain_period_s and flush every flush_period_s; the last drain comes after
    the parent set the stop flag, closed the pipe or died, or SIGTERM arrived."""
    watch = ParentWatch(STDIN_FD, cfg.parent_pid)
    next_flush = time.monotonic() + cfg.flush_period_s
    while True:
        gone = watch.wait(cfg.drain_period_s)
        stopping = gone or header[S.H_STOP] != 0 or term["flag"]
        timing.timed_drain(drainer)
        publish(header, drainer, timing)
        if stopping:
            return
        if time.monotonic() >= next_flush:
            drainer.flush(cfg.flush_timeout_s)
            next_flush = time.monotonic() + cfg.flush_period_s


def _send_rest(header, drainer: RerunDrainer) -> bool:
    """Final drain, final drop counts, flush (bounded by what close() waits, else
    PARENT_DEATH_FLUSH_S); True if the parent asked for the stop (and waits for us)."""
    requested = header[S.H_STOP] != 0
    drainer.drain_final()
    drainer.log_final_counts(header[S.H_LAST_T_SIM_NS] if requested else 0)
    budget = 0.8 * header[S.H_CLOSE_TIMEOUT_MS] / 1e3 if requested else PARENT_DEATH_FLUSH_S
    drainer.flush(max(budget, 0.05))
    return requested


def _detach(seg: S.TelemetrySegment, rows: TelemetryRing, events: list[EventLogRing]) -> None:
    """Move the rings onto private storage, then unmap the block."""
    rows.detach(copy=False)
    for ring in events:
        ring.detach(copy=False)
    seg.close()
