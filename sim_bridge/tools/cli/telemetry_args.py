"""`hsv run` telemetry options -> each process's --telemetry spec; the run's merged recording."""
from __future__ import annotations

import sys
import uuid
from pathlib import Path

import numpy as np

from fcs.icd.address import AddressError, parse_address
from fcs.icd.telemetry import observer_error_schema
from sim_bridge.tools.telemetry.merge import merge_rrd
from fcs.runtime.telemetry.sink import display_available

DEFAULT_SERVE_PORT = 9877
VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"


def add_telemetry_arguments(p) -> None:
    p.add_argument("--telemetry", choices=("on", "off"), default="on",
                   help="lockstep/realtime: rerun telemetry from both processes into RUN_DIR/run.rrd (default on)")
    p.add_argument("--telemetry-rate", type=int, default=100,
                   help="telemetry rows per second of simulated time (default 100; 1000 = every step)")
    p.add_argument("--viewer", action="store_true",
                   help="spawn the bundled rerun viewer and stream the run to it (needs a display)")
    p.add_argument("--connect", metavar="URL",
                   help="stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy")
    p.add_argument("--serve", nargs="?", const=str(DEFAULT_SERVE_PORT), metavar="[ADDR:]PORT",
                   help=f"host a gRPC server on 127.0.0.1:PORT (default {DEFAULT_SERVE_PORT}; ADDR:PORT: on that "
                        "address, e.g. the workstation's on the bench network for a flight computer on a board) "
                        "that a viewer can attach to late without losing data: rerun rerun+http://ADDR:PORT/proxy")


def process_telemetry_args(args) -> tuple[list[str], list[str]]:
    """(plant args, fcs args) for the options; says clearly when a viewer cannot be spawned."""
    if args.telemetry == "off":
        return ["--telemetry", "off"], ["--telemetry", "off"]
    plant, fcs = ["rrd"], ["rrd"]
    if args.connect:
        plant.append(f"connect:{args.connect}")
        fcs.append(f"connect:{args.connect}")
    if args.viewer:
        if display_available():
            plant.append("viewer")  # the plant starts first and spawns it; the fcs connects to it
            fcs.append(f"connect:{VIEWER_URL}")
        else:
            print("hsv: --viewer: no display (DISPLAY / WAYLAND_DISPLAY unset), not spawning a viewer; the "
                  "recording is still written: open it later with `rerun RUN_DIR/run.rrd`, or use --serve",
                  file=sys.stderr)
    if args.serve:
        host, port = serve_address(args.serve)
        plant.append(f"serve:{host}:{port}")
        fcs.append(f"connect:rerun+http://{host}:{port}/proxy")
    rid = str(uuid.uuid4())
    common = ["--recording-id", rid, "--telemetry-rate", str(args.telemetry_rate)]
    return (["--telemetry", ",".join(plant), *common],
            ["--telemetry", ",".join(fcs), *common])  # the fcs sends the run's dashboard


def serve_address(text: str) -> tuple[str, int]:
    """(host, port) of --serve [ADDR:]PORT; ValueError naming the option if malformed."""
    try:
        a = parse_address(str(text), "--serve", allow_port_zero=False)
    except AddressError as exc:
        raise ValueError(str(exc)) from None
    return a.host, a.port


def recording_id(plant_args: list[str]) -> str | None:
    return plant_args[plant_args.index("--recording-id") + 1] if "--recording-id" in plant_args else None


def write_observer_error(path: Path, hist: dict, rid: str, rate_hz: int) -> bool:
    """/observer_error/{gamma,alpha}_deg = truth - estimate, from the joined history (both
    processes' data), as a recording of its own to merge into the run's."""
    if "gamma_est_rad" not in hist or not np.any(np.isfinite(hist["gamma_est_rad"])):
        return False
    import rerun as rr  # heavy: only when the run's recording is written
    t = hist["t_s"]
    step = max(1, int(round(1.0 / (rate_hz * (t[1] - t[0])))) if len(t) > 1 else 1)
    sel = slice(0, len(t), step)
    rec = rr.RecordingStream("hsv-hil", recording_id=rid)
    rec.save(str(path))
    times = rr.TimeColumn("sim_time", duration=t[sel])
    for ch, (truth, est) in zip(observer_error_schema().channels,
                                (("gamma_rad", "gamma_est_rad"), ("alpha_rad", "alpha_est_rad"))):
        rec.log(ch.entity_path, rr.SeriesLines(colors=[ch.color], names=[ch.display_name]), static=True)
        err = np.degrees(hist[truth][sel] - hist[est][sel])
        rec.send_columns(ch.entity_path, indexes=[times], columns=rr.Scalars.columns(scalars=err))
    rec.flush()
    rec.disconnect()
    return True


def merge_run_recording(run_dir: Path, hist: dict, rid: str | None, rate_hz: int) -> dict:
    """RUN_DIR/run.rrd from plant.rrd, fcs.rrd and the observer error; returns what happened."""
    parts = [p for p in (run_dir / "plant.rrd", run_dir / "fcs.rrd") if p.exists()]
    if not parts:
        return {"run_rrd": None}
    extra = run_dir / "observer_error.rrd"
    if rid and write_observer_error(extra, hist, rid, rate_hz):
        parts.append(extra)
    out = run_dir / "run.rrd"
    try:
        merge_rrd(parts, out)
    except Exception as exc:  # the per-process files stay; say so
        return {"run_rrd": None, "merge_error": str(exc), "parts": [str(p) for p in parts]}
    return {"run_rrd": str(out), "parts": [p.name for p in parts]}
