"""The ground-station port's options (sim-bridge --gcs-*, declared in sim_bridge.app.options.PlantOptions):
their checks across options, and the factory."""
from __future__ import annotations

from pathlib import Path

from fcs.icd.key_file import KeyFileError, load_key_file
from fcs.runtime.process.options import StartupError
from sim_bridge.app.gcs_port import GcsPort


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
