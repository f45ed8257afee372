"""The `sim-bridge` process's options: the command line, parsed into one typed, checked record.

Every numeric option is checked for finiteness and its documented range before anything is created
(StartupError names the option; the process exits 2). `hsv run` parses the arguments it is about to
pass, so a bad option is refused before either process starts.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace

from fcs.icd.address import AddressError, UdpAddress, address_option, parse_address, signing_refusal
from fcs.runtime.process.options import CommonOptions, StartupError, add_common_arguments, parse_typed
from sim_bridge.app.gcs.options import GCS_RANGES, add_gcs_arguments


@dataclass(frozen=True)
class PlantOptions(CommonOptions):
    """What the plant process was asked to do (units in the names)."""

    bind: str = ""                      # own address ADDR:PORT (resolved: never empty after parsing)
    port: int = 14600
    no_tlog: bool = False
    gcs_port: int = 0
    gcs_rate_hz: int = 10
    gcs_bind_port: int = 0
    gcs_signing: str = "off"
    gcs_key_file: str | None = None
    gcs_rx_per_step: int = 8
    gcs_rx_per_s: int = 400
    connect_timeout_s: float = 30.0
    resend_ms: float = 5.0
    lockstep_timeout_s: float = 10.0
    failsafe_timeout_ms: float = 50.0
    failsafe_grace_ms: float = 200.0
    lanes: int = 1
    lane_switch_ms: float = 35.0
    lane_steady_ms: float = 500.0
    lane_alive_ms: float = 500.0
    standby_window_steps: int = 200

    @property
    def bind_address(self) -> UdpAddress:
        return parse_address(self.bind or f"127.0.0.1:{self.port}", "--bind")


def build_parser(description: str = "") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sim-bridge", description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True,
                   help="built-in scenario name (fig2..fig7) or scenario TOML path: plant preset, initial "
                        "offsets, sensors, duration, time step")
    add_common_arguments(p, peer="fcs", rrd_name="plant.rrd")
    p.add_argument("--bind", metavar="ADDR[:PORT]",
                   help="IPv4 address and UDP port to listen on, e.g. 10.200.0.1:14600 for a flight computer on "
                        "another machine (default 127.0.0.1:14600). Off loopback the link must be signed (--key-file)")
    p.add_argument("--port", type=int, default=None,
                   help="UDP port to listen on, 127.0.0.1 (default 14600; 0: any free port; the older form of --bind)")
    p.add_argument("--no-tlog", action="store_true", help="do not write traffic.tlog")
    add_gcs_arguments(p)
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
    g = p.add_argument_group("redundant flight computers (sim_bridge.app.lanes)")
    g.add_argument("--lanes", type=int, default=1, choices=(1, 2),
                   help="2: a primary (system 1) and a hot standby (system 3, `fcs --standby`) on the same port; "
                        "the plant applies one lane's commands at a time (default 1)")
    g.add_argument("--lane-switch-ms", type=float, default=35.0,
                   help="switch to a fresh, healthy standby that is in step after the active lane's commands have "
                        "stopped this long while the plant ran (default 35; docs/standby.md)")
    g.add_argument("--lane-steady-ms", type=float, default=500.0,
                   help="a standby takes over only after its status has come without a break this long (and, "
                        "for a deposed lane, since it was deposed: the hysteresis; default 500)")
    g.add_argument("--lane-alive-ms", type=float, default=500.0,
                   help="a lane is alive if heard within this time (it sends HSV_LANE_STATUS at 50 Hz; default 500)")
    g.add_argument("--standby-window-steps", type=int, default=200,
                   help="lockstep: sample k waits until the standby has run step k - this (default 200)")
    return p


RANGES = {"port": (0, 65535), **GCS_RANGES, "connect_timeout_s": (0.1, 3600.0),
          "resend_ms": (0.1, 10_000.0), "lockstep_timeout_s": (0.1, 3600.0), "failsafe_timeout_ms": (1.0, 60_000.0),
          "failsafe_grace_ms": (0.0, 60_000.0), "lane_switch_ms": (1.0, 60_000.0),
          "lane_steady_ms": (0.0, 600_000.0), "lane_alive_ms": (10.0, 600_000.0),
          "standby_window_steps": (20, 100_000)}


def parse_options(argv: list[str] | None, description: str = "") -> PlantOptions:
    """PlantOptions from a command line; argparse exits 2 on syntax, StartupError on a bad value
    (a bad address, no key off loopback: one line naming the option)."""
    opts = parse_typed(PlantOptions, build_parser(description), argv, RANGES)
    try:
        own = address_option(opts.bind, opts.port, "--bind", "--port", 14600, peer=False)
    except AddressError as exc:
        raise StartupError(str(exc)) from None
    refusal = signing_refusal(opts.key_file, {"--bind": own})
    if refusal:
        raise StartupError(refusal)
    return replace(opts, bind=str(own), port=own.port)


__all__ = ["PlantOptions", "StartupError", "build_parser", "parse_options"]
