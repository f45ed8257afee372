"""The `fcs` process's options: the command line, parsed into one typed, checked record.

Every numeric option is checked for finiteness and its documented range here, before anything is
created (StartupError names the option; the process exits 2). `hsv run` calls `parse_options` on the
arguments it is about to pass, so a bad option is refused before either process starts.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from pathlib import Path

from fcs.icd.address import (LOOPBACK_HOST, AddressError, UdpAddress, address_option, local_address_for, parse_address,
                             signing_refusal)
from fcs.runtime.process.options import CommonOptions, StartupError, add_common_arguments, parse_typed


@dataclass(frozen=True)
class FcsOptions(CommonOptions):
    """What the flight-computer process was asked to do (units in the names)."""

    config: str | None = None
    plant: str = ""                     # the plant's address ADDR:PORT (resolved: never empty after parsing)
    plant_port: int = 14600
    bind: str = ""                      # own address ADDR:PORT (resolved)
    port: int = 0
    control_budget_us: float = 300.0
    estimator_budget_us: float = 200.0
    sensor_timeout_ms: float = 20.0
    idle_timeout_s: float = 10.0
    phase_us: float = 400.0
    spin_margin_us: float = 0.0
    rt_priority: int = 60
    resume: str | None = None
    no_checkpoint: bool = False
    no_blueprint: bool = False
    standby: bool = False
    cross_channel: str = ""             # the other lane's cross-channel address (resolved; "" = learned)
    cross_channel_port: int = 0
    cross_channel_bind: str = ""        # own cross-channel address (resolved)
    cross_channel_bind_port: int = 0
    xch_rate_hz: float = 10.0
    standby_spin_margin_us: float = 0.0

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
    p.add_argument("--scenario", required=True,
                   help="scenario TOML path (e.g. sim_bridge/scenarios/fig6.toml): the flight computer reads "
                        "its commands, gains and estimator from it")
    add_common_arguments(p, peer="plant", rrd_name="fcs.rrd", spin_margin_us=0.0, rt_priority=60,
                         spin_note=": the flight computer waits for its sample in ppoll, woken by its arrival; "
                                   "a margin polls without sleeping for the last part of the wait to the deadline")
    p.add_argument("--config", help="TOML of gain overrides (same keys as the scenario's [fcs] table), applied last")
    p.add_argument("--plant", metavar="ADDR:PORT",
                   help="the plant's IPv4 address and UDP port, e.g. 10.200.0.1:14600 for a plant on another "
                        "machine (default 127.0.0.1:14600). Off loopback the link must be signed (--key-file)")
    p.add_argument("--plant-port", type=int, default=None,
                   help="the plant's UDP port on 127.0.0.1 (default 14600; the older form of --plant)")
    p.add_argument("--bind", metavar="ADDR[:PORT]",
                   help="own IPv4 address and UDP port (default: 127.0.0.1 for a plant on loopback, else the "
                        "address of the interface that reaches the plant; port: --port)")
    p.add_argument("--port", type=int, default=None, help="own UDP port (default 0: any free port)")
    p.add_argument("--control-budget-us", type=float, default=300.0,
                   help="time budget of the 1 kHz control task; runs over it are counted as overruns (default 300)")
    p.add_argument("--estimator-budget-us", type=float, default=200.0,
                   help="time budget of the slow estimator task (the UKF's 50 Hz correction, compiled: 59 / 88 us "
                        "p50 / p99; the reference kernels' filterpy: 0.7-1.4 ms); default 200, with the control "
                        "task's it must fit one period")
    p.add_argument("--sensor-timeout-ms", type=float, default=20.0,
                   help="realtime: safe mode after this long without a valid sensor sample (default 20)")
    p.add_argument("--idle-timeout-s", type=float, default=10.0,
                   help="give up when the plant has been silent this long (default 10)")
    p.add_argument("--phase-us", type=float, default=400.0,
                   help="realtime: the deadline of each cycle after the sample grid (default 400). Cycle k runs "
                        "as soon as sample k arrives; at this deadline it runs on the newest sample there is "
                        "(counted as a stale cycle; the sample, when it comes, as a late one). The grid is the "
                        "earliest arrival of the plant's samples on this process's own clock; "
                        "fcs_summary.json's sample_arrival_after_grid_us shows how late they arrive")
    p.add_argument("--resume", nargs="?", const="", metavar="CHECKPOINT",
                   help="warm restart: restore the adaptive state from CHECKPOINT (default RUN_DIR/fcs_checkpoint.bin) "
                        "and take over control from the live plant")
    p.add_argument("--no-checkpoint", action="store_true",
                   help="do not write RUN_DIR/fcs_checkpoint.bin (default: written atomically at 1 Hz)")
    p.add_argument("--no-blueprint", action="store_true",
                   help="do not send the run's dashboard (by default the fcs sends it: it knows both sides' channels)")
    g = p.add_argument_group("redundant pair (hot standby)")
    g.add_argument("--standby", action="store_true",
                   help="be lane B, the hot standby (system id 3): run the law on every sample, send commands "
                        "only while the plant's samples say this lane is the active one; files carry _b")
    g.add_argument("--cross-channel", metavar="ADDR:PORT",
                   help="the other lane's cross-channel address (its ready file's xch_port), e.g. 10.200.0.3:14700 "
                        "for a lane on another board; a primary given it is lane A of a pair")
    g.add_argument("--cross-channel-port", type=int, default=None,
                   help="the other lane's cross-channel port on 127.0.0.1 (the older form of --cross-channel). "
                        "Default: learned from the other lane's first frame")
    g.add_argument("--cross-channel-bind", metavar="ADDR[:PORT]",
                   help="own cross-channel address (default: 127.0.0.1, or the interface that reaches "
                        "--cross-channel; port: --cross-channel-bind-port)")
    g.add_argument("--cross-channel-bind-port", type=int, default=None,
                   help="own cross-channel UDP port (default 0: any free port, written as xch_port in the ready file)")
    g.add_argument("--xch-rate-hz", type=float, default=10.0,
                   help="rate of the active lane's state snapshots to the standby (default 10; 0: no cross-channel "
                        "link); it must divide the loop rate")
    g.add_argument("--standby-spin-margin-us", type=float, default=0.0,
                   help="realtime: --spin-margin-us while this lane is the standby (default 0: it waits for its "
                        "samples in ppoll like the active lane, and never spins)")
    return p


RANGES = {"plant_port": (1, 65535), "port": (0, 65535), "control_budget_us": (1.0, 1e6),
          "estimator_budget_us": (1.0, 1e6), "sensor_timeout_ms": (1.0, 60_000.0), "idle_timeout_s": (0.1, 3600.0),
          "phase_us": (0.0, 1e6), "cross_channel_port": (0, 65535), "cross_channel_bind_port": (0, 65535),
          "xch_rate_hz": (0.0, 1000.0), "standby_spin_margin_us": (0.0, 1e6)}


def parse_options(argv: list[str] | None, description: str = "", here: bool = True) -> FcsOptions:
    """FcsOptions from a command line; argparse exits 2 on syntax, StartupError on a bad value
    (a bad address, no key off loopback: one line naming the option). here=False: the command line is
    for another machine (`hsv run --remote-fcs` checks the board's): its own address is not looked up."""
    opts = parse_typed(FcsOptions, build_parser(description), argv, RANGES)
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
