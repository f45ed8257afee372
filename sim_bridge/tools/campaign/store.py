"""The campaign's results on disk: one row a run, written as it arrives, never lost, never twice.

A Parquet file has no footer until it is closed, so rows are not appended to one open file: each
run's row (scalars + its decimated history) is written to a hidden temp file in parts/, fsynced and
renamed to parts/run-NNNNNN.parquet (fcs.runtime.process.files.atomic_file). A crash or a stop loses at most the runs in flight; a run
that a retried task delivers twice overwrites its own file with identical content. `compact()` merges
results.parquet (if any) and the parts into

  results.parquet    one row a run, sorted by run index, deduplicated by run index (first kept)
  histories.parquet  run, t_s, h_ft, h_d_ft, V_fps, V_d_fps, elevator_deg (float32 lists)

written to temporary files and renamed, and only then deletes the merged parts, so a crash during
compaction loses nothing either. `done_indices()` is what --resume skips.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from fcs.runtime.process.files import atomic_file
from sim_bridge.tools.campaign.run_metrics import HISTORY_CHANNELS

RESULTS = "results.parquet"
HISTORIES = "histories.parquet"
HIST_PREFIX = "hist:"
_PART = re.compile(r"^run-(\d+)\.parquet$")
_TYPES = {"number": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}


def arrow_type(kind_or_value) -> pa.DataType | None:
    if isinstance(kind_or_value, str) and kind_or_value in _TYPES:
        return _TYPES[kind_or_value]
    v = kind_or_value
    if isinstance(v, bool):
        return pa.bool_()
    if isinstance(v, int):
        return pa.int64()
    if isinstance(v, float):
        return pa.float64()
    if isinstance(v, str):
        return pa.string()
    return None


class ResultStore:
    def __init__(self, folder: str | Path, column_types: dict[str, str] | None = None) -> None:
        """column_types: the declared kind of known columns (so a column that is None in the first
        rows still gets its real type); other columns are typed from their values."""
        self.folder = Path(folder)
        self.parts = self.folder / "parts"
        self.parts.mkdir(parents=True, exist_ok=True)
        self.column_types = dict(column_types or {})
        self.bytes_written = 0

    # -- writing --------------------------------------------------------------------------------
    def _schema_for(self, row: dict) -> pa.Schema:
        fields = []
        for k, v in row.items():
            t = arrow_type(self.column_types[k]) if k in self.column_types else arrow_type(v)
            fields.append(pa.field(k, t if t is not None else pa.null()))
        return pa.schema(fields)

    def write(self, row: dict, history: dict[str, np.ndarray] | None) -> Path:
        """Row `row` (must hold "run") and its history (None: none kept), atomically as one part file."""
        index = int(row["run"])
        schema = self._schema_for(row)
        cols = [pa.array([row[f.name]], type=f.type) for f in schema]
        names = list(schema.names)
        for name in HISTORY_CHANNELS if history is not None else ():
            arr = history.get(name)
            values = np.asarray(arr if arr is not None else [], dtype=np.float32)
            cols.append(pa.array([values], type=pa.list_(pa.float32())))
            names.append(HIST_PREFIX + name)
        table = pa.Table.from_arrays(cols, names=names)
        final = self.parts / f"run-{index:06d}.parquet"
        with atomic_file(final, fsync=True) as fh:
            pq.write_table(table, fh, compression="snappy")
            self.bytes_written += fh.tell()
        return final

    # -- reading --------------------------------------------------------------------------------
    def part_files(self) -> list[tuple[int, Path]]:
        out = []
        for p in self.parts.iterdir():
            m = _PART.match(p.name)
            if m:
                out.append((int(m.group(1)), p))
        return sorted(out)

    def done_indices(self) -> set[int]:
        done = {i for i, _ in self.part_files()}
        path = self.folder / RESULTS
        if path.exists():
            done.update(int(x) for x in pq.read_table(path, columns=["run"]).column("run").to_pylist())
        return done

    def read_results(self) -> pa.Table | None:
        path = self.folder / RESULTS
        return pq.read_table(path) if path.exists() else None

    def read_histories(self) -> pa.Table | None:
        path = self.folder / HISTORIES
        return pq.read_table(path) if path.exists() else None

    def histories_by_run(self) -> dict[int, dict[str, np.ndarray]]:
        """{run: {channel: float32 array}} from histories.parquet (zero-copy slices)."""
        t = self.read_histories()
        if t is None:
            return {}
        runs = t.column("run").to_pylist()
        out: dict[int, dict] = {r: {} for r in runs}
        for name in t.column_names:
            if name == "run":
                continue
            col = t.column(name).combine_chunks()
            offsets = col.offsets.to_numpy()
            values = col.values.to_numpy(zero_copy_only=False)
            for k, r in enumerate(runs):
                out[r][name] = values[offsets[k]:offsets[k + 1]]
        return out

    # -- compaction -----------------------------------------------------------------------------
    def compact(self) -> int:
        """Merge results.parquet and all part files; returns the number of rows."""
        res_tables, hist_tables, merged = [], [], []
        old_res, old_hist = self.read_results(), self.read_histories()
        if old_res is not None:
            res_tables.append(old_res)
        if old_hist is not None:
            hist_tables.append(old_hist)
        bad = []
        for _, path in self.part_files():
            try:
                t = pq.read_table(path)
            except (OSError, pa.ArrowException):
                bad.append(path)   # cannot happen with the atomic rename; kept aside, the run is re-run
                continue
            hist_names = [n for n in t.column_names if n.startswith(HIST_PREFIX)]
            res_tables.append(t.drop_columns(hist_names))
            if hist_names:
                h = t.select(["run", *hist_names])
                hist_tables.append(h.rename_columns(["run", *[n[len(HIST_PREFIX):] for n in hist_names]]))
            merged.append(path)
        for path in bad:
            os.replace(path, path.with_suffix(".bad"))  # a quarantine move of a whole file, not a write
        if not res_tables:
            return 0
        results = _dedupe(pa.concat_tables(res_tables, promote_options="permissive"))
        histories = _dedupe(pa.concat_tables(hist_tables, promote_options="permissive")) if hist_tables else None
        _write_atomic(results, self.folder / RESULTS)
        if histories is not None:
            _write_atomic(histories, self.folder / HISTORIES)
        for path in merged:
            path.unlink(missing_ok=True)
        return results.num_rows


def _dedupe(t: pa.Table) -> pa.Table:
    """Sorted by run index, the first row of each index (compacted rows come before parts)."""
    runs = t.column("run").to_numpy()
    _, first = np.unique(runs, return_index=True)
    return t.take(pa.array(np.sort(first))).sort_by("run")


def _write_atomic(t: pa.Table, path: Path) -> None:
    with atomic_file(path, fsync=True) as fh:
        pq.write_table(t, fh, compression="zstd")
