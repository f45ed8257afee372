"""Command-line options and start-up steps shared by the `fcs` and `sim-bridge` processes (each option
declared once, fcs.runtime.process.option_fields)."""
from __future__ import annotations

import argparse
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from fcs.runtime.executive import rt_policy
# StartupError is imported from here by the processes
from fcs.runtime.process.option_fields import StartupError, check_ranges, option, record_from  # noqa: F401
from fcs.runtime.telemetry.sink import TelemetrySinkError, parse_telemetry_spec


@dataclass(frozen=True)
class CommonOptions:
    """The options both processes have; each process's record extends it (and names its `CLI` context:
    the peer process, its recording's file name, a note on its spin margin)."""

    scenario: str = option("", "the scenario", cli_default=None, required=True)   # each process words its own
    mode: str = option("lockstep", "lockstep: one step per exchanged sample/command, simulated time, deterministic; "
                       "realtime: a fixed rate on the monotonic clock whatever the other side does",
                       choices=("lockstep", "realtime"))
    key_file: str = option("", "32-byte MAVLink 2 signing key file, mode 0600 (make one with `hsv keygen PATH`); "
                           "the key itself is never taken on the command line. Required: every frame is signed, "
                           "and off loopback a process without it refuses to start")
    run_dir: str = option(".", "folder for this process's outputs (default: .)")
    ready_file: str | None = option(None, "write {'port': N, 'pid': P} here (atomically) once ready")
    duration: float | None = option(None, "override the scenario's duration [s]", range=(1e-3, 3600.0))
    spin_margin_us: float = option(50.0, "realtime: sleep (clock_nanosleep to an absolute deadline) until this long "
                                   "before each tick, then spin on the clock (default {default}{spin_note})",
                                   range=(0.0, 1e6))
    spin_wait_us: float = option(2000.0, "lockstep: poll the socket without sleeping for this long before blocking "
                                 "(default 2000)", range=(0.0, 1e6))
    pin_cpu: int = option(-1, "realtime: pin the loop to this CPU (default: not pinned; `hsv run` pins each loop to a "
                          "CPU of its own when the machine has one per loop and one more for the helpers)",
                          range=(-1, 4095))
    rt_priority: int = option(50, "realtime: the loop's SCHED_FIFO priority, 1-99 (default {default}); real-time "
                              "scheduling (SCHED_FIFO, mlockall, absolute sleeps) is on by default where the OS "
                              "allows it, and the log's first lines say what took effect",
                              range=(1, 99), nargs="?", const="=default")
    no_rt: bool = option(False, "realtime: no real-time scheduling (SCHED_OTHER, memory not locked, not pinned)")
    telemetry: str = option("off", "rerun telemetry sinks, comma-separated: off (default) | rrd[:PATH] (default "
                            "PATH: RUN_DIR/{rrd_name}) | connect[:URL] | serve[:PORT] | viewer")
    telemetry_rate: int = option(100, "telemetry rows per second of simulated time (default 100; 1000 = every step)",
                                 range=(1, 100_000))
    recording_id: str = option("", "rerun recording id shared with the {peer} process (default: a new one)")

    CLI: ClassVar[dict] = {"peer": "", "rrd_name": "", "spin_note": ""}


def parse_typed(cls, parser: argparse.ArgumentParser, argv):
    """`cls` (a CommonOptions record) from a command line built by `add_options(parser, cls)`: argparse
    exits 2 on syntax; a value outside its range raises StartupError naming it."""
    args = parser.parse_args(argv)
    check_ranges(args, cls)
    return record_from(cls, args)


def check_task_rates(loop_rate_hz: int, rates: dict[str, int]) -> None:
    """Each option's rate [Hz] (option name -> value) must divide the loop rate (the executive runs a
    task every loop_rate_hz / rate ticks); StartupError naming the option otherwise."""
    for name, rate in rates.items():
        if rate and loop_rate_hz % rate:
            raise StartupError(f"{name} {rate} must divide the loop rate {loop_rate_hz} Hz "
                               f"(1 / dt_s of the scenario)")


def telemetry_sinks(args, run_dir: Path, rrd_name: str):
    """(SinkConfig, recording id) from --telemetry / --recording-id; StartupError if malformed."""
    try:
        sinks = parse_telemetry_spec(args.telemetry, default_rrd=str(run_dir / rrd_name))
    except TelemetrySinkError as exc:
        raise StartupError(f"--telemetry: {exc}") from exc
    if args.telemetry_rate <= 0:
        raise StartupError("--telemetry-rate must be positive")
    return sinks, (args.recording_id or str(uuid.uuid4()))


def apply_realtime_settings(args, log):
    """The loop's real-time policy (fcs.runtime.executive.rt_policy) in real-time mode, one log line saying
    what took effect; lockstep runs on simulated time and keeps the ordinary policy. Returns the RtStatus
    (None in lockstep)."""
    if args.mode != "realtime":
        log("real time: not used in lockstep (simulated time; the loop blocks on the other process)")
        return None
    status = rt_policy.apply_loop_policy(not args.no_rt, args.rt_priority, args.pin_cpu if args.pin_cpu >= 0 else None)
    log(status.line)
    return status
