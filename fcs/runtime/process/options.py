"""Command-line options and start-up steps shared by the `fcs` and `sim-bridge` processes."""
from __future__ import annotations

import argparse
import math
import uuid
from dataclasses import dataclass, fields
from pathlib import Path

from fcs.runtime.executive import rt_policy
from fcs.runtime.telemetry.sink import TelemetrySinkError, parse_telemetry_spec


class StartupError(ValueError):
    """Bad command-line input found before the loop starts (the process exits 2)."""


@dataclass(frozen=True)
class CommonOptions:
    """The options both processes have (add_common_arguments); each process's record extends it."""

    scenario: str = ""
    key_file: str = ""
    mode: str = "lockstep"                  # lockstep | realtime
    run_dir: str = "."
    ready_file: str | None = None
    duration: float | None = None
    spin_margin_us: float = 50.0
    spin_wait_us: float = 2000.0
    pin_cpu: int = -1
    rt_priority: int = 50
    no_rt: bool = False
    telemetry: str = "off"
    telemetry_rate: int = 100
    recording_id: str = ""


def parse_typed(cls, parser: argparse.ArgumentParser, argv, ranges: dict):
    """`cls` (a CommonOptions record) from a command line: argparse exits 2 on syntax; a value outside
    its range (`ranges`: option -> (lo, hi), plus the common ones) raises StartupError naming it."""
    args = parser.parse_args(argv)
    check_common(args)
    for name, (lo, hi) in ranges.items():
        in_range(args, name, lo, hi)
    names = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in vars(args).items() if k in names})


def add_common_arguments(p: argparse.ArgumentParser, peer: str, rrd_name: str,
                         spin_margin_us: float = 50.0, spin_note: str = "", rt_priority: int = 50) -> None:
    """Options both processes have: mode, key, run folder, real-time settings, telemetry."""
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="lockstep: one step per exchanged sample/command, simulated time, deterministic; "
                        "realtime: a fixed rate on the monotonic clock whatever the other side does")
    p.add_argument("--key-file", default="",
                   help="32-byte MAVLink 2 signing key file, mode 0600 (make one with `hsv keygen PATH`); "
                        "the key itself is never taken on the command line. Required: every frame is signed, "
                        "and off loopback a process without it refuses to start")
    p.add_argument("--run-dir", default=".", help="folder for this process's outputs (default: .)")
    p.add_argument("--ready-file", help="write {'port': N, 'pid': P} here (atomically) once ready")
    p.add_argument("--duration", type=float, help="override the scenario's duration [s]")
    p.add_argument("--spin-margin-us", type=float, default=spin_margin_us,
                   help="realtime: sleep (clock_nanosleep to an absolute deadline) until this long before each "
                        f"tick, then spin on the clock (default {spin_margin_us:g}{spin_note})")
    p.add_argument("--spin-wait-us", type=float, default=2000.0,
                   help="lockstep: poll the socket without sleeping for this long before blocking (default 2000)")
    p.add_argument("--pin-cpu", type=int, default=-1,
                   help="realtime: pin the loop to this CPU (default: not pinned; `hsv run` pins each loop to a "
                        "CPU of its own when the machine has one per loop and one more for the helpers)")
    p.add_argument("--rt-priority", type=int, nargs="?", const=rt_priority, default=rt_priority,
                   help=f"realtime: the loop's SCHED_FIFO priority, 1-99 (default {rt_priority}); real-time "
                        "scheduling (SCHED_FIFO, mlockall, absolute sleeps) is on by default where the OS allows "
                        "it, and the log's first lines say what took effect")
    p.add_argument("--no-rt", action="store_true",
                   help="realtime: no real-time scheduling (SCHED_OTHER, memory not locked, not pinned)")
    p.add_argument("--telemetry", default="off",
                   help="rerun telemetry sinks, comma-separated: off (default) | rrd[:PATH] (default PATH: "
                        f"RUN_DIR/{rrd_name}) | connect[:URL] | serve[:PORT] | viewer")
    p.add_argument("--telemetry-rate", type=int, default=100,
                   help="telemetry rows per second of simulated time (default 100; 1000 = every step)")
    p.add_argument("--recording-id", default="",
                   help=f"rerun recording id shared with the {peer} process (default: a new one)")


def in_range(args, name: str, lo: float, hi: float) -> None:
    """args.<name> must be a finite number within [lo, hi], else StartupError naming the option."""
    v = getattr(args, name)
    if v is None:
        return
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise StartupError(f"--{name.replace('_', '-')} must be a finite number in [{lo:g}, {hi:g}], got {v!r}")


def check_common(args) -> None:
    """The common options' ranges (both processes)."""
    in_range(args, "duration", 1e-3, 3600.0)
    in_range(args, "spin_margin_us", 0.0, 1e6)
    in_range(args, "spin_wait_us", 0.0, 1e6)
    in_range(args, "telemetry_rate", 1, 100_000)
    in_range(args, "pin_cpu", -1, 4095)
    in_range(args, "rt_priority", 1, 99)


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
