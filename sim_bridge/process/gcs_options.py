"""Command-line options of the ground-station port (sim-bridge --gcs-*), their checks, and the factory."""
from __future__ import annotations

from pathlib import Path

from fcs.process.process_args import StartupError
from sim_bridge.process.gcs_frames import SIGNING_POLICIES
from sim_bridge.process.gcs_port import GcsPort


def add_gcs_arguments(p) -> None:
    p.add_argument("--gcs-port", type=int, default=0,
                   help="ground-station port: behave as a vehicle towards 127.0.0.1:PORT (MAVProxy "
                        "--master=udpin:127.0.0.1:PORT, QGroundControl: 14550): HEARTBEAT, SYS_STATUS, "
                        "position streams, STATUSTEXT events; read-only parameters; commands refused "
                        "(default 0: off). Unsigned unless --gcs-signing says otherwise")
    p.add_argument("--gcs-rate-hz", type=int, default=10,
                   help="rate of the ground-station position/attitude streams (default 10)")
    p.add_argument("--gcs-bind-port", type=int, default=0,
                   help="local UDP port of the ground-station socket (default 0: any free port; the ground "
                        "station learns it from the first datagram)")
    p.add_argument("--gcs-signing", choices=SIGNING_POLICIES, default="off",
                   help="off (default): frames to the ground station unsigned, its frames read signed or "
                        "not (signatures not checked); sign: frames signed with --gcs-key-file, its signed "
                        "frames checked (bad ones refused), unsigned ones still read; require: as sign, and "
                        "unsigned frames refused. Never the HIL link's key")
    p.add_argument("--gcs-key-file", help="32-byte signing key of the ground-station port (mode 0600, "
                                          "`hsv keygen`); must differ from --key-file")
    p.add_argument("--gcs-rx-per-step", type=int, default=8,
                   help="read at most this many ground-station datagrams per plant step (default 8)")
    p.add_argument("--gcs-rx-per-s", type=int, default=400,
                   help="and at most this many per second; the rest waits in (or is dropped by) the "
                        "kernel and is counted (default 400)")


def check_gcs_arguments(args, link_key: bytes) -> None:
    """Validate the ground-station options; loads args.gcs_key. Raises StartupError (exit 2)."""
    try:
        _check_gcs_arguments(args, link_key)
    except ValueError as exc:
        raise StartupError(str(exc)) from None


def _check_gcs_arguments(args, link_key: bytes) -> None:
    from fcs.link.key_file import KeyFileError, load_key_file
    args.gcs_key = None
    if not args.gcs_port:
        return
    for name in ("gcs_port", "gcs_bind_port"):
        v = getattr(args, name)
        if not 0 <= v <= 65535:
            raise ValueError(f"--{name.replace('_', '-')} must be a UDP port 0..65535, got {v}")
    for name, lo in (("gcs_rate_hz", 1), ("gcs_rx_per_step", 1), ("gcs_rx_per_s", 1)):
        if getattr(args, name) < lo:
            raise ValueError(f"--{name.replace('_', '-')} must be at least {lo}")
    if args.gcs_rate_hz > 100:
        raise ValueError("--gcs-rate-hz must be at most 100")
    if args.gcs_signing == "off":
        return
    if not args.gcs_key_file:
        raise ValueError(f"--gcs-signing {args.gcs_signing} needs --gcs-key-file (its own key)")
    try:
        args.gcs_key = load_key_file(args.gcs_key_file)
    except KeyFileError as exc:
        raise ValueError(f"--gcs-key-file: {exc}") from None
    if args.gcs_key == link_key:
        raise ValueError("--gcs-key-file holds the HIL link's key: a ground station with it could forge "
                         "flight-computer commands; make another with `hsv keygen`")


def port_from_options(opts, scenario, dialect) -> GcsPort | None:
    """The ground-station port the options ask for (None without --gcs-port)."""
    if not getattr(opts, "gcs_port", 0):
        return None
    tlog = Path(opts.tlog).with_name("gcs.tlog") if getattr(opts, "tlog", None) else None
    return GcsPort(dialect, scenario.fcs, opts.gcs_port, opts.gcs_bind_port, opts.gcs_rate_hz, opts.gcs_signing,
                   getattr(opts, "gcs_key", None), opts.gcs_rx_per_step, opts.gcs_rx_per_s, tlog,
                   f"{scenario.name} {opts.mode}, {scenario.duration_s:g} s")
