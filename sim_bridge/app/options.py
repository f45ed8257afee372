"""The `sim-bridge` process's options: the command line, parsed into one typed, checked record.

Each option is declared once, as a field of `PlantOptions` (fcs.runtime.process.option_fields: the parser,
the defaults and the ranges are built from the fields). Every numeric option is checked for finiteness
and its documented range before anything is created
(StartupError names the option; the process exits 2). `hsv run` parses the arguments it is about to
pass, so a bad option is refused before either process starts.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from typing import ClassVar

from fcs.icd.address import AddressError, UdpAddress, address_option, parse_address, signing_refusal
from fcs.runtime.process.option_fields import add_options, option
from fcs.runtime.process.options import CommonOptions, StartupError, parse_typed
from sim_bridge.app.gcs_frames import SIGNING_POLICIES


LANES = "redundant flight computers (sim_bridge.app.lanes)"   # the argument group of the lanes' options


@dataclass(frozen=True)
class PlantOptions(CommonOptions):
    """What the plant process was asked to do (units in the names); each field is its option."""

    CLI: ClassVar[dict] = {"peer": "fcs", "rrd_name": "plant.rrd", "spin_note": ""}

    scenario: str = option("", "built-in scenario name (fig2..fig7) or scenario TOML path: plant preset, initial "
                           "offsets, sensors, duration, time step", cli_default=None, required=True)
    # own address ADDR:PORT (resolved: never empty after parsing)
    bind: str = option("", "IPv4 address and UDP port to listen on, e.g. 10.200.0.1:14600 for a flight computer on "
                       "another machine (default 127.0.0.1:14600). Off loopback the link must be signed (--key-file)",
                       cli_default=None, metavar="ADDR[:PORT]")
    port: int = option(14600, "UDP port to listen on, 127.0.0.1 (default 14600; 0: any free port; the older form of "
                       "--bind)", cli_default=None, range=(0, 65535))
    no_tlog: bool = option(False, "do not write traffic.tlog")
    # the ground-station port (sim_bridge.app.gcs_options)
    gcs_port: int = option(0, "ground-station port: behave as a vehicle towards 127.0.0.1:PORT (MAVProxy "
                           "--master=udpin:127.0.0.1:PORT, QGroundControl: 14550): HEARTBEAT, SYS_STATUS, position "
                           "streams, STATUSTEXT events; read-only parameters; commands refused (default 0: off). "
                           "Unsigned unless --gcs-signing says otherwise", range=(0, 65535))
    gcs_rate_hz: int = option(10, "rate of the ground-station position/attitude streams (default 10)", range=(1, 100))
    gcs_bind_port: int = option(0, "local UDP port of the ground-station socket (default 0: any free port; the "
                                "ground station learns it from the first datagram)", range=(0, 65535))
    gcs_signing: str = option("off", "off (default): frames to the ground station unsigned, its frames read signed or "
                              "not (signatures not checked); sign: frames signed with --gcs-key-file, its signed "
                              "frames checked (bad ones refused), unsigned ones still read; require: as sign, and "
                              "unsigned frames refused. Never the HIL link's key", choices=SIGNING_POLICIES)
    gcs_key_file: str | None = option(None, "32-byte signing key of the ground-station port (mode 0600, "
                                      "`hsv keygen`); must differ from --key-file")
    gcs_rx_per_step: int = option(8, "read at most this many ground-station datagrams per plant step (default 8)",
                                  range=(1, 10_000))
    gcs_rx_per_s: int = option(400, "and at most this many per second; the rest waits in (or is dropped by) the "
                               "kernel and is counted (default 400)", range=(1, 1_000_000))
    connect_timeout_s: float = option(30.0, "give up if the flight computer has not spoken within this time "
                                      "(default 30)", range=(0.1, 3600.0))
    resend_ms: float = option(5.0, "lockstep: resend the sample when its command has not come within this time "
                              "(default 5)", range=(0.1, 10_000.0))
    lockstep_timeout_s: float = option(10.0, "lockstep: give up when one step has waited this long (default 10)",
                                       range=(0.1, 3600.0))
    failsafe_timeout_ms: float = option(50.0, "realtime: hold the last command after this long without a valid one "
                                        "(default 50)", range=(1.0, 60_000.0))
    failsafe_grace_ms: float = option(200.0, "realtime: then command trim throttle and elevator after this further "
                                      "time (default 200)", range=(0.0, 60_000.0))
    lanes: int = option(1, "2: a primary (system 1) and a hot standby (system 3, `fcs --standby`) on the same port; "
                        "the plant applies one lane's commands at a time (default 1)", choices=(1, 2), group=LANES)
    lane_switch_ms: float = option(35.0, "switch to a fresh, healthy standby that is in step after the active lane's "
                                   "commands have stopped this long while the plant ran (default 35; "
                                   "docs/standby.md)", range=(1.0, 60_000.0), group=LANES)
    lane_steady_ms: float = option(500.0, "a standby takes over only after its status has come without a break this "
                                   "long (and, for a deposed lane, since it was deposed: the hysteresis; default "
                                   "500)", range=(0.0, 600_000.0), group=LANES)
    lane_alive_ms: float = option(500.0, "a lane is alive if heard within this time (it sends HSV_LANE_STATUS at 50 "
                                  "Hz; default 500)", range=(10.0, 600_000.0), group=LANES)
    standby_window_steps: int = option(200, "lockstep: sample k waits until the standby has run step k - this "
                                       "(default 200)", range=(20, 100_000), group=LANES)

    @property
    def bind_address(self) -> UdpAddress:
        return parse_address(self.bind or f"127.0.0.1:{self.port}", "--bind")


def build_parser(description: str = "") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sim-bridge", description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_options(p, PlantOptions)
    return p


def parse_options(argv: list[str] | None, description: str = "") -> PlantOptions:
    """PlantOptions from a command line; argparse exits 2 on syntax, StartupError on a bad value
    (a bad address, no key off loopback: one line naming the option)."""
    opts = parse_typed(PlantOptions, build_parser(description), argv)
    try:
        own = address_option(opts.bind, opts.port, "--bind", "--port", 14600, peer=False)
    except AddressError as exc:
        raise StartupError(str(exc)) from None
    refusal = signing_refusal(opts.key_file, {"--bind": own})
    if refusal:
        raise StartupError(refusal)
    return replace(opts, bind=str(own), port=own.port)


__all__ = ["PlantOptions", "StartupError", "build_parser", "parse_options"]
