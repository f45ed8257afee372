"""`hsv collect RUN [--from DIR]`: finish the run folder of `hsv run --remote-fcs`.

The flight computer ran on the board and kept its files there (sim_bridge.tools.cli.remote_fcs).
Once they are here, copied into RUN (`scp -p 'BOARD:DIR/fcs*' RUN/`) or given with --from DIR (the
board's run folder copied or mounted anywhere), this joins them with the plant's exactly as `hsv run`
does for two local processes: history.npz on one step index, metrics.json, the plot, timing.json
(real time) and the merged recording run.rrd (plant.rrd + fcs.rrd + the observer error). A remote
run keeps its parts (a second `hsv collect` merges them again): docs/run-folder.md.

Checked first (exit 2, one line, nothing written): RUN is a run folder of `hsv run` (run.json), the
flight computer's summary and history are there, and its summary names the run's key (key_id): files
of another run are refused. --from copies only the flight computer's outputs (fcs*.npz, .json, .bin,
.rrd, .log; regular files of the user's, never through a symlink), the checkpoint with mode 0600.
"""
from __future__ import annotations

import sys
from pathlib import Path

from fcs.runtime.process.files import PRIVATE_MODE, SHARED_MODE, UnsafeFileError, read_regular, write_atomic
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT
from sim_bridge.tools.cli.remote_fcs import RUN_RECORD, args_from_record, fcs_files_here
from sim_bridge.tools.cli.run_results import collect_results, read_json
from sim_bridge.tools.scenario import ScenarioError, load_scenario

HELP = "Bring a remote flight computer's files into a run folder of `hsv run --remote-fcs` and finish it."
FCS_SUFFIXES = (".npz", ".json", ".bin", ".rrd", ".log")
MAX_FILE_BYTES = 4 << 30


def add_arguments(p) -> None:
    p.add_argument("run_dir", metavar="RUN", help="the run folder `hsv run --remote-fcs` wrote")
    p.add_argument("--from", dest="source", metavar="DIR",
                   help="the board's run folder (copied or mounted here): its flight-computer files are copied "
                        "into RUN first (default: they are in RUN already, e.g. by scp)")


class CollectError(ValueError):
    """Why the run folder cannot be finished (one line)."""


def copy_fcs_files(source: Path, run_dir: Path) -> list[str]:
    """The flight computer's outputs in `source` into `run_dir`; returns their names."""
    if not source.is_dir():
        raise CollectError(f"--from {source}: not a folder")
    names = sorted(p.name for p in source.iterdir()
                   if p.name.startswith("fcs") and p.suffix in FCS_SUFFIXES and not p.name.startswith("fcs.ready"))
    if source.resolve() == run_dir.resolve():
        return names
    data = {}
    for name in names:     # every one read and checked first: a bad one, and nothing is written
        try:
            data[name] = read_regular(source / name, MAX_FILE_BYTES, "flight-computer file")
        except (UnsafeFileError, OSError) as exc:
            raise CollectError(str(exc)) from None
    for name, content in data.items():
        write_atomic(run_dir / name, content, PRIVATE_MODE if name.endswith(".bin") else SHARED_MODE)
    return names


def check_run(run_dir: Path, fcs_dir: Path) -> dict:
    """run.json of RUN, and the flight computer's files in fcs_dir (RUN, or --from) belong to this run;
    CollectError if not (before anything is copied)."""
    rec = read_json(run_dir / RUN_RECORD)
    if not rec:
        raise CollectError(f"{run_dir} is not a run folder of `hsv run` (no readable {RUN_RECORD})")
    if not fcs_files_here(fcs_dir):
        raise CollectError(f"{fcs_dir} has no fcs_summary.json and fcs_history.npz: copy the flight computer's "
                           f"files into {run_dir} first (scp -p 'BOARD:DIR/fcs*' {run_dir}/) or give --from DIR")
    plant_key = read_json(run_dir / "plant_summary.json").get("key_id")
    fcs_key = read_json(fcs_dir / "fcs_summary.json").get("key_id")
    if plant_key and fcs_key != plant_key:
        raise CollectError(f"the flight computer's files in {fcs_dir} are of another run: signed with key id "
                           f"{fcs_key}, this run's key is {plant_key}")
    return rec


def main(args) -> int:
    run_dir = Path(args.run_dir)
    try:
        if not (run_dir / RUN_RECORD).exists():
            raise CollectError(f"{run_dir} is not a run folder of `hsv run` (no {RUN_RECORD})")
        if args.source and not Path(args.source).is_dir():
            raise CollectError(f"--from {args.source}: not a folder")
        rec = check_run(run_dir, Path(args.source) if args.source else run_dir)
        copied = copy_fcs_files(Path(args.source), run_dir) if args.source else []
        sc = load_scenario(str(run_dir / "scenario.toml"))
    except (CollectError, ScenarioError) as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if copied:
        print(f"hsv collect: copied {len(copied)} files of the flight computer: {', '.join(copied)}")
    fcs = read_json(run_dir / "fcs_summary.json")
    fcs_rc = 0 if str(fcs.get("exit_reason", "")).startswith(("done", "stopped by")) else 1
    proxy = read_json(run_dir / "fault_proxy.stats.json") or None
    return collect_results(sc, args_from_record(rec), run_dir, rec.get("plant_exit_code"), fcs_rc,
                           rec.get("stopped_by"), float(rec.get("wall_s") or 0.0), proxy)
