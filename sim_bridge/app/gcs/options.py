"""Command-line options of the ground-station port (sim-bridge --gcs-*), their checks, and the factory."""
from __future__ import annotations

from pathlib import Path

from fcs.icd.key_file import KeyFileError, load_key_file
from fcs.runtime.process.options import StartupError
from sim_bridge.app.gcs.frames import SIGNING_POLICIES
from sim_bridge.app.gcs.port import GcsPort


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


# Ranges of the numeric ground-station options (checked with the process's other options).
GCS_RANGES = {"gcs_port": (0, 65535), "gcs_bind_port": (0, 65535), "gcs_rate_hz": (1, 100),
              "gcs_rx_per_step": (1, 10_000), "gcs_rx_per_s": (1, 1_000_000)}


def gcs_key(opts, link_key: bytes) -> bytes | None:
    """The ground-station port's own signing key (None unsigned); StartupError (exit 2) if it cannot be
    used: missing for a signing policy, unreadable, or the HIL link's key."""
    if not opts.gcs_port or opts.gcs_signing == "off":
        return None
    if not opts.gcs_key_file:
        raise StartupError(f"--gcs-signing {opts.gcs_signing} needs --gcs-key-file (its own key)")
    try:
        key = load_key_file(opts.gcs_key_file)
    except KeyFileError as exc:
        raise StartupError(f"--gcs-key-file: {exc}") from None
    if key == link_key:
        raise StartupError("--gcs-key-file holds the HIL link's key: a ground station with it could forge "
                           "flight-computer commands; make another with `hsv keygen`")
    return key


def port_from_options(opts, key: bytes | None, params, dialect, run_dir: Path, title: str) -> GcsPort | None:
    """The ground-station port the options ask for (None without --gcs-port); its traffic into
    RUN_DIR/gcs.tlog unless --no-tlog."""
    if not opts.gcs_port:
        return None
    tlog = None if opts.no_tlog else run_dir / "gcs.tlog"
    return GcsPort(dialect, params, opts.gcs_port, opts.gcs_bind_port, opts.gcs_rate_hz, opts.gcs_signing,
                   key, opts.gcs_rx_per_step, opts.gcs_rx_per_s, tlog, title)
