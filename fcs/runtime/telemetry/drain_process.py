"""The telemetry drain process: `python -m fcs.runtime.telemetry.drain_process` (started by the recorder).

Reads its `DrainConfig` from stdin, attaches the recorder's shared-memory block, opens the
rerun sinks (all of SinkConfig), logs the static styles and the blueprint once, says "ready",
then every `drain_period_s` sends what the rings hold (`RerunDrainer`) and every
`flush_period_s` flushes. It stops when

  * the parent sets the stop flag and closes the pipe (close()): final drain, final drop
    counts, flush, close the sinks (the .rrd gets its footer), exit 0; the parent unlinks;
  * the parent dies (stdin end-of-file or a new parent pid, SIGKILL included) or SIGTERM:
    the same final drain up to the parent's last published row, then it unlinks the block.

SIGINT is ignored (Ctrl-C in a terminal reaches the whole process group: the parent's close()
decides when the drain ends).

Scheduling: a child inherits the CPU affinity, policy and nice value of the thread that
started it - typically the control loop, possibly pinned to a CPU and SCHED_FIFO. Before any
thread exists (numpy and rerun start theirs at import, so they are imported only after this),
`isolate()` drops a real-time policy to SCHED_OTHER, sets nice to max(inherited, 0) + `--nice`,
and moves off the CPUs given by `--avoid-cpus` (the loop's pinned CPUs) when others exist.
"""
from __future__ import annotations

import os
import select
import signal
import sys
import time
import traceback

STDIN_FD = 0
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


def isolate(avoid_cpus: set[int], nice_increment: int) -> str:
    """Scheduling of this (still single-threaded) process; returns what it ended up with."""
    notes = []
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            notes.append("inherited real-time policy dropped")
    except (OSError, AttributeError) as exc:
        notes.append(f"policy unchanged ({exc})")
    try:
        current = os.getpriority(os.PRIO_PROCESS, 0)
        target = min(19, max(current, 0) + max(0, nice_increment))
        if target > current:
            os.setpriority(os.PRIO_PROCESS, 0, target)
    except OSError as exc:
        notes.append(f"nice unchanged ({exc})")
    try:
        cpus = set(range(os.cpu_count() or 1)) - avoid_cpus
        if avoid_cpus and cpus:
            os.sched_setaffinity(0, cpus)
    except (OSError, AttributeError) as exc:
        notes.append(f"affinity unchanged ({exc})")
    try:
        policy = "SCHED_OTHER" if os.sched_getscheduler(0) == os.SCHED_OTHER else "real-time"
        state = (f"{policy}, nice {os.getpriority(os.PRIO_PROCESS, 0)}, "
                 f"cpus {sorted(os.sched_getaffinity(0))}")
    except (OSError, AttributeError):
        state = "scheduling unknown"
    return "; ".join([state] + notes)


def _parse_args(argv: list[str]) -> tuple[set[int], int]:
    avoid, nice = set(), 0
    for flag, value in zip(argv[::2], argv[1::2]):
        if flag == "--avoid-cpus" and value:
            avoid = {int(c) for c in value.split(",")}
        elif flag == "--nice":
            nice = int(value)
    return avoid, nice


def _publish(header, drainer, drains: int, max_drain_ns: int) -> None:
    from fcs.runtime.telemetry import shm_segment as S

    table = drainer.event_table
    header[S.H_ROWS_SENT] = drainer.rows_sent
    header[S.H_EVENTS_SENT] = drainer.events_sent
    header[S.H_DRAINS] = drains
    header[S.H_MAX_DRAIN_NS] = max_drain_ns
    header[S.H_SEND_ERRORS] = drainer.send_errors
    header[S.H_FLUSH_FAILURES] = drainer.flush_failures
    header[S.H_UNKNOWN_CODES] = table.unknown_codes
    header[S.H_FORMAT_ERRORS] = table.format_errors
    header[S.H_ROWS_TORN] = drainer.rows_torn
    header[S.H_EVENTS_TORN] = drainer.events_torn
    header[S.H_CPU_NS] = time.process_time_ns()
    header[S.H_HEARTBEAT_NS] = time.monotonic_ns()


def run(cfg, status, term: dict, scheduling: str) -> int:
    """Attach, open sinks, drain until told or orphaned; returns the exit code."""
    import rerun as rr

    from fcs.runtime.telemetry import shm_segment as S
    from fcs.runtime.telemetry.blueprint import build_blueprint
    from fcs.runtime.telemetry.drainer import RerunDrainer
    from fcs.runtime.telemetry.events import EventRing
    from fcs.runtime.telemetry.ring import TelemetryRing
    from fcs.runtime.telemetry.ring_storage import private_event_storage, private_row_storage
    from fcs.runtime.telemetry.sink import TelemetrySinkError, open_sinks

    try:
        seg = S.TelemetrySegment.attach(cfg.shm_name, cfg.layout)
    except S.SegmentError as exc:
        status.send("fatal", category="internal", message=str(exc))
        return 2
    lay = cfg.layout
    rows = TelemetryRing(lay.n_channels, lay.row_capacity, storage=seg.rows)
    events = [EventRing(lay.event_capacity, storage) for storage in seg.events]
    header = seg.header
    rec = None
    try:
        try:
            opened = open_sinks(cfg.sinks)
        except TelemetrySinkError as exc:
            status.send("fatal", category="sink", message=str(exc))
            return 2
        ready = dict(sinks=opened.names, serve_uri=opened.serve_uri,
                     viewer_pid=opened.viewer_pid, problems=opened.problems, pid=os.getpid(),
                     scheduling=scheduling)
        if not opened.sinks:
            status.send("ready", enabled=False, **ready)
            return 0
        rec = rr.RecordingStream(cfg.application_id, recording_id=cfg.recording_id)
        rec.set_sinks(*opened.sinks)
        if cfg.recording_name:
            rec.send_recording_name(cfg.recording_name)
        drainer = RerunDrainer(rec, cfg.schema, cfg.event_table, rows, events, status.problem)
        drainer.log_static_styles()
        if cfg.blueprint is not False:
            blueprint = build_blueprint(cfg.schema) if cfg.blueprint is True else cfg.blueprint
            rec.send_blueprint(blueprint, make_active=True, make_default=True)
        header[S.H_STATE] = S.STATE_RUNNING
        _publish(header, drainer, 0, 0)
        status.send("ready", enabled=True, **ready)

        watch = ParentWatch(STDIN_FD, cfg.parent_pid)
        drains, max_drain_ns = 0, 0
        next_flush = time.monotonic() + cfg.flush_period_s
        while True:
            gone = watch.wait(cfg.drain_period_s)
            stopping = gone or header[S.H_STOP] != 0 or term["flag"]
            t0 = time.monotonic_ns()
            drainer.drain_all()
            drains += 1
            max_drain_ns = max(max_drain_ns, time.monotonic_ns() - t0)
            _publish(header, drainer, drains, max_drain_ns)
            if stopping:
                break
            if time.monotonic() >= next_flush:
                drainer.flush(cfg.flush_timeout_s)
                next_flush = time.monotonic() + cfg.flush_period_s

        requested = header[S.H_STOP] != 0   # close() asked, and waits for us
        drainer.drain_final()
        drainer.log_final_counts(header[S.H_LAST_T_SIM_NS] if requested else 0)
        budget = 0.8 * header[S.H_CLOSE_TIMEOUT_MS] / 1e3 if requested else PARENT_DEATH_FLUSH_S
        drainer.flush(max(budget, 0.05))
        rec.disconnect()   # closes the sinks: the .rrd gets its footer
        rec = None
        _publish(header, drainer, drains, max_drain_ns)
        header[S.H_STATE] = S.STATE_FINISHED
        unlinked = False
        if not requested:  # orphaned (or SIGTERM): nobody else will remove the block
            unlinked = seg.unlink()
        status.send("final", unlinked=unlinked)
        return 0
    finally:
        if rec is not None:
            try:
                rec.disconnect()
            except Exception:
                pass
        rows.bind(private_row_storage(lay.n_channels, lay.row_capacity), copy=False)
        for ring in events:
            ring.bind(private_event_storage(lay.event_capacity), copy=False)
        header = None
        seg.close()


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    term = {"flag": False}
    signal.signal(signal.SIGTERM, lambda signum, frame: term.update(flag=True))
    try:
        avoid, nice = _parse_args(sys.argv[1:] if argv is None else argv)
    except ValueError:
        avoid, nice = set(), 0
    scheduling = isolate(avoid, nice)   # before numpy/rerun exist (their threads inherit it)
    from fcs.runtime.telemetry.drain_protocol import StatusWriter, read_config

    status = StatusWriter(os.dup(1))
    os.dup2(2, 1)   # stray prints go to stderr, never into the status channel
    try:
        cfg = read_config(STDIN_FD)
    except Exception as exc:
        status.send("fatal", category="config",
                    message=f"drain process could not load its configuration: {exc!r}")
        return 2
    try:
        return run(cfg, status, term, scheduling)
    except Exception as exc:
        traceback.print_exc(file=sys.stderr)
        status.send("fatal", category="internal", message=f"telemetry drain process failed: {exc!r}")
        return 1


if __name__ == "__main__":
    sys.exit(main())
