"""Read an .rrd back (rerun.chunk.RrdReader) for tests and acceptance checks.

`read_rrd(path)` returns, per entity path, the number of temporal rows and the arrays of
(sim_time [ns], wall_time [ns], value) sorted by sim_time, the text/level of TextLog rows, the
static components (e.g. SeriesLines names/colors), the recording stores found and whether a
blueprint is present. Works on files without a footer (a process killed with SIGKILL).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

try:   # a private binding of rerun (0.41): without it, footers are reported missing
    from rerun_bindings import check_for_rrd_footer
except ImportError:
    check_for_rrd_footer = None

from fcs.runtime.telemetry.columns import SIM_TIMELINE, WALL_TIMELINE

_SCALAR = "Scalars:scalars"
_TEXT = "TextLog:text"
_LEVEL = "TextLog:level"


@dataclass
class EntityData:
    """Temporal rows of one entity, sorted by sim_time (arrays are empty if absent)."""

    path: str
    n_rows: int = 0
    sim_time_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    wall_time_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    values: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float64))
    texts: list[str] = field(default_factory=list)
    levels: list[str] = field(default_factory=list)
    static: dict[str, object] = field(default_factory=dict)


@dataclass
class BlueprintView:
    """One view of a blueprint stored in the file: class ("TimeSeries", "TextLog"), display
    name, origin and content queries (entity paths / expressions)."""

    view_class: str
    name: str
    origin: str
    queries: list[str]


@dataclass
class RrdContents:
    path: Path
    recordings: list[tuple[str, str]]          # (application_id, recording_id)
    blueprint_count: int
    entities: dict[str, EntityData]
    has_footer: bool
    blueprint_views: list[BlueprintView] = field(default_factory=list)  # of the first blueprint

    @property
    def has_blueprint(self) -> bool:
        return self.blueprint_count > 0

    def rows(self, path: str) -> int:
        """Temporal row count of an entity (0 if absent)."""
        entity = self.entities.get(path)
        return entity.n_rows if entity is not None else 0


def _time_ns(column: pa.Array) -> np.ndarray:
    return np.asarray(column.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=np.int64)


def _first_or_none(column: pa.Array) -> list:
    """One element per row of a list<...> component column (None for empty/null rows)."""
    out = []
    for row in column.to_pylist():
        out.append(row[0] if row else None)
    return out


def _component_values(batch: pa.RecordBatch) -> dict[str, object]:
    """Last value of every data column of a batch (index/control columns skipped)."""
    out = {}
    for name in batch.schema.names:
        meta = batch.schema.field(name).metadata or {}
        if name.startswith("rerun.") or meta.get(b"rerun:kind") == b"index":
            continue
        value = batch.column(name).to_pylist()[-1]
        out[name] = value[0] if isinstance(value, list) and len(value) == 1 else value
    return out


def _blueprint_views(reader: RrdReader, store) -> list[BlueprintView]:
    views: dict[str, dict[str, object]] = {}
    for chunk in reader.stream(store=store).to_chunks():
        parts = chunk.entity_path.strip("/").split("/")
        if len(parts) < 2 or parts[0] != "view":
            continue
        views.setdefault(parts[1], {}).update(_component_values(chunk.to_record_batch()))
    out = []
    for fields in views.values():
        queries = fields.get("ViewContents:query", [])
        out.append(BlueprintView(
            view_class=str(fields.get("ViewBlueprint:class_identifier", "")),
            name=str(fields.get("ViewBlueprint:display_name", "")),
            origin=str(fields.get("ViewBlueprint:space_origin", "")),
            queries=list(queries) if isinstance(queries, list) else [str(queries)]))
    return out


def read_rrd(path: str | Path) -> RrdContents:
    """Everything the telemetry tests need from one .rrd file (all recording stores merged)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such .rrd file: {path}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer" RerunWarning for killed processes
        reader = RrdReader(path)
        recordings = reader.recordings()
        blueprints = reader.blueprints()
        try:
            has_footer = bool(check_for_rrd_footer(str(path))) if check_for_rrd_footer else False
        except Exception:
            has_footer = False
        views = _blueprint_views(reader, blueprints[0]) if blueprints else []
        parts: dict[str, dict[str, list]] = {}
        entities: dict[str, EntityData] = {}
        for store in recordings:
            for chunk in reader.stream(store=store).to_chunks():
                entity = entities.setdefault(chunk.entity_path, EntityData(chunk.entity_path))
                batch = chunk.to_record_batch()
                names = batch.schema.names
                if chunk.is_static:
                    for name in names:
                        if not name.startswith("rerun."):
                            entity.static[name] = batch.column(name).to_pylist()[-1]
                    continue
                acc = parts.setdefault(chunk.entity_path, {"sim": [], "wall": [], "val": [],
                                                           "text": [], "level": []})
                n = batch.num_rows
                acc["sim"].append(_time_ns(batch.column(SIM_TIMELINE)) if SIM_TIMELINE in names
                                  else np.full(n, -1, np.int64))
                acc["wall"].append(_time_ns(batch.column(WALL_TIMELINE)) if WALL_TIMELINE in names
                                   else np.full(n, -1, np.int64))
                if _SCALAR in names:
                    vals = _first_or_none(batch.column(_SCALAR))
                    acc["val"].append(np.array([np.nan if v is None else v for v in vals]))
                else:
                    acc["val"].append(np.full(n, np.nan))
                acc["text"] += (_first_or_none(batch.column(_TEXT)) if _TEXT in names else [None] * n)
                acc["level"] += (_first_or_none(batch.column(_LEVEL)) if _LEVEL in names
                                 else [None] * n)
    for name, acc in parts.items():
        sim = np.concatenate(acc["sim"])
        order = np.argsort(sim, kind="stable")
        entity = entities[name]
        entity.n_rows = int(sim.shape[0])
        entity.sim_time_ns = sim[order]
        entity.wall_time_ns = np.concatenate(acc["wall"])[order]
        entity.values = np.concatenate(acc["val"]).astype(np.float64)[order]
        entity.texts = [acc["text"][i] for i in order]
        entity.levels = [acc["level"][i] for i in order]
    return RrdContents(path=path,
                       recordings=[(s.application_id, s.recording_id) for s in recordings],
                       blueprint_count=len(blueprints), entities=entities, has_footer=has_footer,
                       blueprint_views=views)
