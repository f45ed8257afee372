"""The telemetry drain process: `python -m fcs.runtime.telemetry.drain_process` (started by the recorder).

Reads its `DrainConfig` from stdin, attaches the recorder's shared-memory block, opens the
rerun sinks (all of SinkConfig), logs the static styles and the blueprint once, says "ready",
then every `drain_period_s` sends what the rings hold (`RerunDrainer`) and every
`flush_period_s` flushes (the steps: `drain_loop`). It stops when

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
import signal
import sys
import traceback

from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_FAILED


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


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    term = {"flag": False}
    signal.signal(signal.SIGTERM, lambda signum, frame: term.update(flag=True))
    try:
        avoid, nice = _parse_args(sys.argv[1:] if argv is None else argv)
    except ValueError:
        avoid, nice = set(), 0
    scheduling = isolate(avoid, nice)
    # Imported only now, on purpose: they load numpy and rerun, whose threads inherit the
    # scheduling isolate() just set (until here only the standard library is loaded).
    from fcs.runtime.telemetry.drain_loop import run
    from fcs.runtime.telemetry.drain_protocol import STDIN_FD, StatusWriter, read_config

    status = StatusWriter(os.dup(1))
    os.dup2(2, 1)   # stray prints go to stderr, never into the status channel
    try:
        cfg = read_config(STDIN_FD)
    except Exception as exc:
        status.send("fatal", category="config",
                    message=f"drain process could not load its configuration: {exc!r}")
        return EXIT_BAD_INPUT
    try:
        return run(cfg, status, term, scheduling)
    except Exception as exc:
        traceback.print_exc(file=sys.stderr)
        status.send("fatal", category="internal", message=f"telemetry drain process failed: {exc!r}")
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
