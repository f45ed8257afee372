"""The `fcs` process's options: the command line, parsed into one typed, checked record.

Each option is declared once, as a field of `FcsOptions` (fcs.runtime.process.option_fields: the parser,
the defaults and the ranges are built from the fields). Every numeric option is checked for finiteness
and its documented range before anything is created (StartupError names the option; the process exits 2). `hsv run` calls `parse_options` on the
arguments it is about to pass, so a bad option is refused before either process starts.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from pathlib import Path
from typing import ClassVar

from fcs.icd.address import (LOOPBACK_HOST, AddressError, UdpAddress, address_option, local_address_for, parse_address,
                             signing_refusal)
from fcs.runtime.process.option_fields import add_options, option, redefault
from fcs.runtime.process.options import CommonOptions, StartupError, parse_typed

PAIR = "redundant pair (hot standby)"   # the argument group of the standby's options


@dataclass(frozen=True)
class FcsOptions(CommonOptions):
    """What the flight-computer process was asked to do (units in the names); each field is its option."""

    CLI: ClassVar[dict] = {"peer": "plant", "rrd_name": "fcs.rrd",
                           "spin_note": ": the flight computer waits for its sample in ppoll, woken by its arrival; "
                                        "a margin polls without sleeping for the last part of the wait to the deadline"}

    scenario: str = option("", "scenario TOML path (e.g. sim_bridge/scenarios/fig6.toml): the flight computer reads "
                           "its commands, gains and estimator from it", cli_default=None, required=True)
    spin_margin_us: float = redefault(CommonOptions, "spin_margin_us", 0.0)
    rt_priority: int = redefault(CommonOptions, "rt_priority", 60)
    config: str | None = option(None, "TOML of gain overrides (same keys as the scenario's [fcs] table), applied last")
    # the plant's address ADDR:PORT (resolved: never empty after parsing)
    plant: str = option("", "the plant's IPv4 address and UDP port, e.g. 10.200.0.1:14600 for a plant on another "
                        "machine (default 127.0.0.1:14600). Off loopback the link must be signed (--key-file)",
                        cli_default=None, metavar="ADDR:PORT")
    plant_port: int = option(14600, "the plant's UDP port on 127.0.0.1 (default 14600; the older form of --plant)",
                             cli_default=None, range=(1, 65535))
    bind: str = option("", "own IPv4 address and UDP port (default: 127.0.0.1 for a plant on loopback, else the "
                       "address of the interface that reaches the plant; port: --port)",
                       cli_default=None, metavar="ADDR[:PORT]")                      # own address (resolved)
    port: int = option(0, "own UDP port (default 0: any free port)", cli_default=None, range=(0, 65535))
    control_budget_us: float = option(300.0, "time budget of the 1 kHz control task; runs over it are counted as "
                                      "overruns (default 300)", range=(1.0, 1e6))
    estimator_budget_us: float = option(200.0, "time budget of the slow estimator task (the UKF's 50 Hz correction, "
                                        "compiled: 59 / 88 us p50 / p99; the reference kernels' filterpy: 0.7-1.4 ms); "
                                        "default 200, with the control task's it must fit one period",
                                        range=(1.0, 1e6))
    sensor_timeout_ms: float = option(20.0, "realtime: safe mode after this long without a valid sensor sample "
                                      "(default 20)", range=(1.0, 60_000.0))
    idle_timeout_s: float = option(10.0, "give up when the plant has been silent this long (default 10)",
                                   range=(0.1, 3600.0))
    phase_us: float = option(400.0, "realtime: the deadline of each cycle after the sample grid (default 400). Cycle "
                             "k runs as soon as sample k arrives; at this deadline it runs on the newest sample there "
                             "is (counted as a stale cycle; the sample, when it comes, as a late one). The grid is the "
                             "earliest arrival of the plant's samples on this process's own clock; "
                             "fcs_summary.json's sample_arrival_after_grid_us shows how late they arrive",
                             range=(0.0, 1e6))
    resume: str | None = option(None, "warm restart: restore the adaptive state from CHECKPOINT (default "
                                "RUN_DIR/fcs_checkpoint.bin) and take over control from the live plant",
                                nargs="?", const="", metavar="CHECKPOINT")
    no_checkpoint: bool = option(False, "do not write RUN_DIR/fcs_checkpoint.bin (default: written atomically at 1 Hz)")
    no_blueprint: bool = option(False, "do not send the run's dashboard (by default the fcs sends it: it knows both "
                                "sides' channels)")
    standby: bool = option(False, "be lane B, the hot standby (system id 3): run the law on every sample, send "
                           "commands only while the plant's samples say this lane is the active one; files carry _b",
                           group=PAIR)
    # the other lane's cross-channel address (resolved; "" = learned)
    cross_channel: str = option("", "the other lane's cross-channel address (its ready file's xch_port), e.g. "
                                "10.200.0.3:14700 for a lane on another board; a primary given it is lane A of a pair",
                                cli_default=None, metavar="ADDR:PORT", group=PAIR)
    cross_channel_port: int = option(0, "the other lane's cross-channel port on 127.0.0.1 (the older form of "
                                     "--cross-channel). Default: learned from the other lane's first frame",
                                     cli_default=None, range=(0, 65535), group=PAIR)
    cross_channel_bind: str = option("", "own cross-channel address (default: 127.0.0.1, or the interface that "
                                     "reaches --cross-channel; port: --cross-channel-bind-port)",
                                     cli_default=None, metavar="ADDR[:PORT]", group=PAIR)   # (resolved)
    cross_channel_bind_port: int = option(0, "own cross-channel UDP port (default 0: any free port, written as "
                                          "xch_port in the ready file)", cli_default=None, range=(0, 65535),
                                          group=PAIR)
    xch_rate_hz: float = option(10.0, "rate of the active lane's state snapshots to the standby (default 10; 0: no "
                                "cross-channel link); it must divide the loop rate", range=(0.0, 1000.0), group=PAIR)
    standby_spin_margin_us: float = option(0.0, "realtime: --spin-margin-us while this lane is the standby (default "
                                           "0: it waits for its samples in ppoll like the active lane, and never "
                                           "spins)", range=(0.0, 1e6), group=PAIR)

    @property
    def lane(self) -> int:
        """0: the primary flight computer (lane A), 1: the hot standby (lane B, `--standby`)."""
        return 1 if self.standby else 0

    @property
    def in_pair(self) -> bool:
        """One lane of a redundant pair (the standby, or a primary told where its standby is)."""
        return self.standby or self.cross_channel_port > 0

    # The addresses (a record built without parse_options, e.g. by a benchmark: loopback at the ports)
    @property
    def plant_address(self) -> UdpAddress:
        return parse_address(self.plant or f"{LOOPBACK_HOST}:{self.plant_port}", "--plant")

    @property
    def bind_address(self) -> UdpAddress:
        return parse_address(self.bind or f"{LOOPBACK_HOST}:{self.port or 0}", "--bind")

    @property
    def cross_channel_address(self) -> UdpAddress | None:
        if self.cross_channel:
            return parse_address(self.cross_channel, "--cross-channel")
        return UdpAddress(LOOPBACK_HOST, self.cross_channel_port) if self.cross_channel_port else None

    @property
    def cross_channel_bind_address(self) -> UdpAddress:
        return parse_address(self.cross_channel_bind or f"{LOOPBACK_HOST}:{self.cross_channel_bind_port or 0}",
                             "--cross-channel-bind")

    @property
    def file_tag(self) -> str:
        """Lane B's files carry `_b` (fcs_b_summary.json, ...); lane A's are the usual ones."""
        return "_b" if self.standby else ""

    @property
    def checkpoint_path(self) -> str | None:
        return None if self.no_checkpoint else str(Path(self.run_dir) / f"fcs{self.file_tag}_checkpoint.bin")


def build_parser(description: str = "") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fcs", description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_options(p, FcsOptions)
    return p


def parse_options(argv: list[str] | None, description: str = "", here: bool = True) -> FcsOptions:
    """FcsOptions from a command line; argparse exits 2 on syntax, StartupError on a bad value
    (a bad address, no key off loopback: one line naming the option). here=False: the command line is
    for another machine (`hsv run --remote-fcs` checks the board's): its own address is not looked up."""
    opts = parse_typed(FcsOptions, build_parser(description), argv)
    try:
        return resolve_addresses(opts, here)
    except AddressError as exc:
        raise StartupError(str(exc)) from None


def resolve_addresses(opts: FcsOptions, here: bool = True) -> FcsOptions:
    """Every address option in its ADDR:PORT form (and the port options to match). The key is checked
    before any route is looked up: without one, an address off loopback is refused first (StartupError)."""
    plant = address_option(opts.plant, opts.plant_port, "--plant", "--plant-port", 14600, peer=True)
    xch = (address_option(opts.cross_channel, opts.cross_channel_port, "--cross-channel", "--cross-channel-port",
                          0, peer=True) if opts.cross_channel or opts.cross_channel_port else None)
    given = {"--bind": opts.bind, "--cross-channel-bind": opts.cross_channel_bind}
    refusal = signing_refusal(opts.key_file, {"--plant": plant, "--cross-channel": xch, **{
        k: address_option(v, None, k, k, 0, peer=False) if v else None for k, v in given.items()}})
    if refusal:
        raise StartupError(refusal)
    own = _own_address(opts.bind, opts.port, "--bind", "--port", plant if here else None)
    xch_own = _own_address(opts.cross_channel_bind, opts.cross_channel_bind_port, "--cross-channel-bind",
                           "--cross-channel-bind-port", xch if here else None)
    return replace(opts, plant=str(plant), plant_port=plant.port, bind=str(own), port=own.port,
                   cross_channel=str(xch) if xch else "", cross_channel_port=xch.port if xch else 0,
                   cross_channel_bind=str(xch_own), cross_channel_bind_port=xch_own.port)


def _own_address(text, port, option: str, port_option: str, peer: UdpAddress | None) -> UdpAddress:
    """The address given, else the interface that reaches `peer` (loopback for none or a loopback peer)."""
    if not text:
        text = local_address_for(peer) if peer is not None else LOOPBACK_HOST
    return address_option(text, port, option, port_option, 0, peer=False)


__all__ = ["FcsOptions", "StartupError", "build_parser", "parse_options"]
