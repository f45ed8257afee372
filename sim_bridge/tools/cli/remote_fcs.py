"""`hsv run --remote-fcs`: the plant here, the flight computer on another machine (the board).

The plant (or, with --faults, the fault proxy in front of it) listens on `--bind ADDR:PORT`, the
workstation's address on the bench network. `hsv run` writes the run folder as usual (the fresh key,
scenario.toml, the plant's files) and prints what to do on the board: copy the key and the scenario
there (mode 0600 kept), and the exact `fcs ...` command line, which is also in fcs_command.txt. The
flight computer's own files (history, summary, perf, checkpoint, its .rrd and log) stay on the board,
in its --run-dir (`--board-dir`, by default the run folder's own path: the same relative path on
both machines, each working in its copy of the project); `hsv collect RUN --from DIR` brings them
in and finishes the run folder (metrics, plots, timing, the merged recording).

run.json records what `hsv collect` needs to finish it later (mode, telemetry, recording id, ...).
"""
from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from fcs.icd.address import AddressError, parse_address
from fcs.runtime.process.files import write_atomic, write_json_atomic
from sim_bridge.tools.cli.telemetry_args import serve_address

DEFAULT_BIND = "127.0.0.1:14600"
BOARD_FILES = ("link.key", "scenario.toml")           # what the board needs from the run folder
CONNECT_TIMEOUT_S = 600                               # a person starts the flight computer by hand
RUN_RECORD = "run.json"


def add_arguments(p) -> None:
    g = p.add_argument_group("flight computer on another machine (docs/two-machines.md)")
    g.add_argument("--remote-fcs", action="store_true",
                   help="lockstep/realtime: start only the plant here and wait for a flight computer started by "
                        "hand on another machine; prints its exact `fcs ...` command line (also in fcs_command.txt)")
    g.add_argument("--bind", metavar="ADDR[:PORT]",
                   help=f"with --remote-fcs: where the plant (or the fault proxy) listens, this machine's address on "
                        f"the bench network, e.g. 10.200.0.1:14600 (default {DEFAULT_BIND})")
    g.add_argument("--board-dir", metavar="DIR",
                   help="with --remote-fcs: the flight computer's run folder on the board, as its command line "
                        "names it (default: the run folder's path here, relative to the current folder)")
    g.add_argument("--board", metavar="SSH_TARGET", default="BOARD",
                   help="with --remote-fcs: the board as ssh/scp name it (user@host), only for the printed copy "
                        "commands (default: BOARD)")
    g.add_argument("--board-project", metavar="DIR", default="hsv-hil",
                   help="with --remote-fcs: the project's folder on the board relative to the ssh user's home, only "
                        "for the printed copy commands of a relative --board-dir (default: hsv-hil)")


def bind_address(args):
    return parse_address(args.bind or DEFAULT_BIND, "--bind", allow_port_zero=True)


def refusal(args) -> str | None:
    """Why these --remote-fcs options cannot work (one line), or None."""
    if not getattr(args, "remote_fcs", False):
        if args.bind or args.board_dir:
            return "--bind and --board-dir are for --remote-fcs (without it both processes run here, on loopback)"
        return None
    if args.mode == "inprocess":
        return "--remote-fcs needs --mode lockstep or realtime"
    if getattr(args, "standby", False):
        return "--remote-fcs with --standby: start the plant with --plant-arg=--lanes=2 and both lanes by hand " \
               "(docs/two-machines.md)"
    try:
        bind = bind_address(args)
    except AddressError as exc:
        return str(exc)
    if getattr(args, "viewer", False):
        return (f"--viewer spawns a viewer on 127.0.0.1, which the board cannot reach: use --serve {bind.host}:9877 "
                f"(or --connect with a viewer started as `rerun --bind {bind.host}`)")
    if args.connect:
        host = args.connect.split("//", 1)[-1].split(":", 1)[0]
        if host.startswith("127."):
            return f"--connect {args.connect}: the board cannot reach this machine's 127.0.0.1; give the viewer's " \
                   f"address on the bench network"
    if args.serve:
        try:
            host, port = serve_address(args.serve)
        except ValueError as exc:
            return str(exc)
        if ":" not in str(args.serve):
            args.serve = f"{bind.host}:{port}"      # the workstation's address: the board streams to it
        elif host.startswith("127."):
            return f"--serve {args.serve}: the board cannot reach this machine's 127.0.0.1; serve on {bind.host}"
    return None


def plant_listen_arguments(args) -> list[str]:
    """The plant's address options: the bench address, or loopback behind the fault proxy."""
    if getattr(args, "faults", None):
        return ["--port", "0"]
    return ["--bind", str(bind_address(args)), "--connect-timeout-s", str(CONNECT_TIMEOUT_S)]


def board_dir(args, run_dir: Path) -> str:
    if args.board_dir:
        return args.board_dir
    try:
        return str(run_dir.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return f"logs/{run_dir.name}"


def fcs_command(args, run_dir: Path, tlm_fcs: list[str], plant_address: str) -> list[str]:
    """The exact command line of the flight computer on the board (paths in its run folder there)."""
    bd = board_dir(args, run_dir)
    return [".venv/bin/fcs", "--scenario", f"{bd}/scenario.toml", "--mode", args.mode, "--key-file",
            f"{bd}/link.key", "--run-dir", bd, "--plant", plant_address, *tlm_fcs,
            *(getattr(args, "fcs_args", []) or [])]


def announce(args, run_dir: Path, argv: list[str], listening: str) -> None:
    """fcs_command.txt and the instructions for the board, on stdout."""
    bd, board = board_dir(args, run_dir), args.board
    remote = bd if bd.startswith("/") else f"{args.board_project}/{bd}"    # as ssh and scp see it
    line = shlex.join(argv)
    files = " ".join(str(run_dir / f) for f in BOARD_FILES)
    print(f"hsv: the plant waits for the flight computer on {listening} (up to {CONNECT_TIMEOUT_S} s). On the board,\n"
          f"  in its copy of the project (`make venv` there once):\n"
          f"  1. the key and the scenario (scp -p keeps the key's mode 0600):\n"
          f"       ssh {board} 'mkdir -p -m 700 {remote}' && scp -p {files} {board}:{remote}/\n"
          f"  2. the flight computer, in {args.board_project}:\n"
          f"       {line}\n"
          f"  3. when the run is over, here: its files into the run folder, then finish it:\n"
          f"       scp -p '{board}:{remote}/fcs*' {run_dir}/ && .venv/bin/hsv collect {run_dir}\n"
          f"  (firewall: UDP {listening} from the board; docs/two-machines.md)", flush=True)
    write_atomic(run_dir / "fcs_command.txt", (line + "\n").encode())     # after the text: a reader of both


def fcs_files_here(run_dir: Path) -> bool:
    return (run_dir / "fcs_summary.json").exists() and (run_dir / "fcs_history.npz").exists()


def after_run(run_dir: Path, code: int) -> int:
    """The plant's side is done: say what is missing (the flight computer's files) and how to finish."""
    if fcs_files_here(run_dir):
        return code
    print(f"hsv: the flight computer's files are on the board: its history, estimates and timing are not in "
          f"metrics.json yet. Copy them here (step 3 above) and finish the run folder with\n"
          f"  .venv/bin/hsv collect {run_dir}   (or --from DIR: the board's run folder, copied or mounted here)",
          flush=True)
    return code


def write_run_record(args, run_dir: Path, extra: dict | None = None) -> None:
    """run.json: how this run was flown, for `hsv collect` (and the reader)."""
    rec = {"mode": args.mode, "telemetry": args.telemetry, "telemetry_rate": args.telemetry_rate,
           "recording_id": getattr(args, "recording_id", None), "no_plots": bool(args.no_plots),
           "remote_fcs": bool(getattr(args, "remote_fcs", False)), "faults": getattr(args, "faults", None),
           **(extra or {})}
    write_json_atomic(run_dir / RUN_RECORD, rec)


def args_from_record(rec: dict) -> argparse.Namespace:
    """The arguments collect_results reads, from run.json."""
    return argparse.Namespace(mode=rec.get("mode", "lockstep"), telemetry=rec.get("telemetry", "off"),
                              telemetry_rate=int(rec.get("telemetry_rate", 100)),
                              recording_id=rec.get("recording_id"), no_plots=bool(rec.get("no_plots")))
