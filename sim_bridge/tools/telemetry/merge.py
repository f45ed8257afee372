"""Merge the per-process .rrd files of one run into a single file that `rerun FILE` opens.

rerun 0.41 ships this in its bundled CLI: `rerun rrd merge a.rrd b.rrd -o out.rrd` (keeps
recordings, blueprints and properties), and `rerun rrd optimize a.rrd b.rrd -o out.rrd`, which
also compacts the many small chunks a live recorder writes (one per entity per drain) into
large ones, so the viewer loads long runs much faster. Both accept files without a footer
(a process killed with SIGKILL). Inputs sharing application id + recording id become one
recording.

If the bundled binary is missing, the fallback re-writes the recording chunks with
`rerun.chunk.RrdReader` + `LazyChunkStream.merge(...).write_rrd(...)`; that path keeps the data
but not the blueprint (the fallback is reported in the return value).
"""
from __future__ import annotations

import subprocess
import warnings
from pathlib import Path

from fcs.runtime.process.files import atomic_path
from fcs.runtime.telemetry.sink import bundled_rerun_executable

MERGE_TIMEOUT_S = 300.0


class MergeError(RuntimeError):
    """Merging failed; the message says why (inputs are never modified)."""


def merge_rrd(files: list[str | Path], out: str | Path, *, compact: bool = True,
              use_cli: bool = True) -> str:
    """Merge `files` into `out`; returns the method used ("optimize", "merge" or "python").

    compact: run `rrd optimize` (merge + compaction) instead of plain `rrd merge`.
    use_cli: False forces the pure-Python fallback (data only, no blueprint).
    """
    paths = [Path(f) for f in files]
    if not paths:
        raise MergeError("merge_rrd needs at least one input file")
    for p in paths:
        if not p.is_file():
            raise MergeError(f"input .rrd not found: {p}")
    out = Path(out)
    if any(out.resolve() == p.resolve() for p in paths):
        raise MergeError(f"output {out} is also an input")
    if not out.parent.is_dir():
        raise MergeError(f"output directory {out.parent} does not exist")
    exe = bundled_rerun_executable() if use_cli else None
    if exe is None:
        _merge_python(paths, out)
        return "python"
    command = "optimize" if compact else "merge"
    with atomic_path(out) as tmp:  # published only when the tool succeeded; removed otherwise
        try:
            result = subprocess.run([exe, "rrd", command, *map(str, paths), "-o", str(tmp)],
                                    stdin=subprocess.DEVNULL, capture_output=True, text=True,
                                    timeout=MERGE_TIMEOUT_S)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise MergeError(f"rerun rrd {command} could not run: {exc}") from exc
        if result.returncode != 0 or not tmp.is_file():
            tail = (result.stderr or result.stdout).strip().splitlines()[-5:]
            raise MergeError(f"rerun rrd {command} failed (exit {result.returncode}): "
                             + " | ".join(tail))
    return command


def _merge_python(paths: list[Path], out: Path) -> None:
    from rerun.chunk import LazyChunkStream, RrdReader  # heavy (rerun): only when merging

    streams, ids = [], set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for p in paths:
            reader = RrdReader(p)
            for store in reader.recordings():
                ids.add((store.application_id, store.recording_id))
                streams.append(reader.stream(store=store))
    if len(ids) != 1:
        raise MergeError(f"python fallback merges exactly one recording, found {sorted(ids)}")
    app_id, rec_id = ids.pop()
    with atomic_path(out) as tmp:
        LazyChunkStream.merge(*streams).write_rrd(str(tmp), application_id=app_id, recording_id=rec_id)
