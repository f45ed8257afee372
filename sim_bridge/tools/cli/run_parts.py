"""The run folder holds one copy of each thing: the per-process parts go once the merge is verified.

A two-process run writes its parts (plant_history.npz and fcs_history.npz; plant.rrd, fcs.rrd and
observer_error.rrd) and `hsv run` merges them into history.npz and run.rrd. Each part is then read
back against the merged file and removed only if the merge holds all of it: a history part when every
one of its channels is in history.npz with the same rows (same count, same values); the recordings
when run.rrd has, for every entity, as many rows as the parts together. A part the merge does not hold
(a merge that failed, a history truncated to the shorter process, the standby's lane histories, which
history.npz combines step by step) is kept, and the run says why. `hsv run --keep-parts` keeps them
all; a --remote-fcs run keeps them for `hsv collect`. Off the run: after both processes have exited.
"""
from __future__ import annotations

import warnings
from collections import Counter
from pathlib import Path

import numpy as np

from sim_bridge.app.history import load_history

HISTORY_PARTS = ("plant_history.npz", "fcs_history.npz", "fcs_b_history.npz")
RRD_PARTS = ("plant.rrd", "fcs.rrd", "observer_error.rrd")


def drop_verified_parts(run_dir: Path, rrd_merged: bool) -> dict:
    """Remove the parts the merged history.npz and run.rrd verifiably hold; what was removed, kept, why."""
    removed, kept = [], {}
    _history_parts(run_dir, removed, kept)
    if rrd_merged:
        _rrd_parts(run_dir, removed, kept)
    for name in removed:
        (run_dir / name).unlink(missing_ok=True)
    return {"removed": removed, "kept": kept}


def _history_parts(run_dir: Path, removed: list, kept: dict) -> None:
    parts = [n for n in HISTORY_PARTS if (run_dir / n).is_file()]
    if not parts:
        return
    try:
        merged = load_history(run_dir / "history.npz")
    except (OSError, ValueError) as exc:
        kept.update({n: f"history.npz cannot be read back ({exc})" for n in parts})
        return
    for name in parts:
        try:
            part = load_history(run_dir / name)
        except (OSError, ValueError) as exc:
            kept[name] = f"cannot be read ({exc})"
            continue
        why = _history_difference(part, merged)
        if why is None:
            removed.append(name)
        else:
            kept[name] = why


def _history_difference(part: dict, merged: dict) -> str | None:
    """Why `merged` does not hold all of `part`, or None."""
    for key, values in part.items():
        if key not in merged:
            return f"history.npz lacks its channel {key}"
        if len(merged[key]) != len(values):
            return f"history.npz has {len(merged[key])} rows of {key}, the part {len(values)}"
        if not np.array_equal(merged[key], values, equal_nan=values.dtype.kind == "f"):
            return f"history.npz differs from it in {key}"
    return None


def _rrd_parts(run_dir: Path, removed: list, kept: dict) -> None:
    parts = [n for n in RRD_PARTS if (run_dir / n).is_file()]
    if not parts:
        return
    try:
        merged = rrd_row_counts(run_dir / "run.rrd")
        together = sum((rrd_row_counts(run_dir / n) for n in parts), Counter())
    except Exception as exc:  # rerun's reader raises its own types on a damaged file
        kept.update({n: f"the recordings cannot be read back ({exc})" for n in parts})
        return
    short = {e: (merged.get(e, 0), n) for e, n in together.items() if merged.get(e, 0) != n}
    if short:
        entity, (m, n) = sorted(short.items())[0]
        kept.update({p: f"run.rrd has {m} rows of {entity}, the parts {n} ({len(short)} entities differ)"
                     for p in parts})
        return
    removed.extend(parts)


def rrd_row_counts(path: Path) -> Counter:
    """Rows (non-static) per entity path in an .rrd file, all its recordings together."""
    from rerun.chunk import RrdReader  # heavy (rerun): only when a run folder is tidied

    counts: Counter = Counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer" for a killed process's recording
        reader = RrdReader(path)
        for store in reader.recordings():
            for chunk in reader.stream(store=store).to_chunks():
                if not chunk.is_static:
                    counts[chunk.entity_path] += chunk.to_record_batch().num_rows
    return counts
