"""The `sim-bridge` process's options: the command line, parsed into one typed, checked record.

Every numeric option is checked for finiteness and its documented range before anything is created
(StartupError names the option; the process exits 2). `hsv run` parses the arguments it is about to
pass, so a bad option is refused before either process starts.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, fields

from fcs.runtime.process.options import StartupError, add_common_arguments, check_common, in_range


@dataclass(frozen=True)
class PlantOptions:
    """What the plant process was asked to do (units in the names)."""

    scenario: str
    key_file: str
    mode: str = "lockstep"
    run_dir: str = "."
    ready_file: str | None = None
    duration: float | None = None
    port: int = 14600
    no_tlog: bool = False
    gcs_port: int = 0
    gcs_rate_hz: int = 10
    connect_timeout_s: float = 30.0
    resend_ms: float = 5.0
    lockstep_timeout_s: float = 10.0
    failsafe_timeout_ms: float = 50.0
    failsafe_grace_ms: float = 200.0
    spin_margin_us: float = 300.0
    spin_wait_us: float = 2000.0
    pin_cpu: int = -1
    rt_priority: bool = False
    telemetry: str = "off"
    telemetry_rate: int = 100
    recording_id: str = ""


def build_parser(description: str = "") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sim-bridge", description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True,
                   help="built-in scenario name (fig2..fig7) or scenario TOML path: plant preset, initial "
                        "offsets, sensors, duration, time step")
    add_common_arguments(p, peer="fcs", rrd_name="plant.rrd")
    p.add_argument("--port", type=int, default=14600, help="UDP port to listen on, 127.0.0.1 (0: any free port)")
    p.add_argument("--no-tlog", action="store_true", help="do not write traffic.tlog")
    p.add_argument("--gcs-port", type=int, default=0,
                   help="also send HEARTBEAT/ATTITUDE/VFR_HUD/GLOBAL_POSITION_INT (signed with the link key, "
                        "send-only) to 127.0.0.1:PORT for a ground station, e.g. 14550 (default: off)")
    p.add_argument("--gcs-rate-hz", type=int, default=10, help="rate of the ground-station messages (default 10)")
    p.add_argument("--connect-timeout-s", type=float, default=30.0,
                   help="give up if the flight computer has not spoken within this time (default 30)")
    p.add_argument("--resend-ms", type=float, default=5.0,
                   help="lockstep: resend the sample when its command has not come within this time (default 5)")
    p.add_argument("--lockstep-timeout-s", type=float, default=10.0,
                   help="lockstep: give up when one step has waited this long (default 10)")
    p.add_argument("--failsafe-timeout-ms", type=float, default=50.0,
                   help="realtime: hold the last command after this long without a valid one (default 50)")
    p.add_argument("--failsafe-grace-ms", type=float, default=200.0,
                   help="realtime: then command trim throttle and elevator after this further time (default 200)")
    return p


def parse_options(argv: list[str] | None, description: str = "") -> PlantOptions:
    """PlantOptions from a command line; argparse exits 2 on syntax, StartupError on a bad value."""
    args = build_parser(description).parse_args(argv)
    check_common(args)
    in_range(args, "port", 0, 65535)
    in_range(args, "gcs_port", 0, 65535)
    in_range(args, "gcs_rate_hz", 1, 100)
    in_range(args, "connect_timeout_s", 0.1, 3600.0)
    in_range(args, "resend_ms", 0.1, 10_000.0)
    in_range(args, "lockstep_timeout_s", 0.1, 3600.0)
    in_range(args, "failsafe_timeout_ms", 1.0, 60_000.0)
    in_range(args, "failsafe_grace_ms", 0.0, 60_000.0)
    names = {f.name for f in fields(PlantOptions)}
    return PlantOptions(**{k: v for k, v in vars(args).items() if k in names})


__all__ = ["PlantOptions", "StartupError", "build_parser", "parse_options"]
