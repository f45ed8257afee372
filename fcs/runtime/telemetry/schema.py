"""Telemetry schema: the caller's list of scalar channels and how each one is styled.

A channel is one scalar time series, stored at its own rerun entity path, e.g.
`/vehicle/state/h_ft`. Its style (display name with the unit, colour) is logged ONCE as static
`SeriesLines` data when a recording starts; afterwards only values are sent.

The hot path addresses channels by column index (`schema.index("/vehicle/state/h_ft")`, looked up
once at start-up) and fills a preallocated float64 row (`schema.new_row()`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

# Entity paths the recorder itself writes; a caller's schema may not use them.
DROPPED_ROWS_PATH = "/telemetry/dropped_rows"
DROPPED_EVENTS_PATH = "/telemetry/dropped_events"
EVENTS_PATH = "/events"
RESERVED_PATHS = frozenset({DROPPED_ROWS_PATH, DROPPED_EVENTS_PATH, EVENTS_PATH})

# One path segment: letters, digits, underscore, dash, dot (no spaces, no rerun escapes).
_SEGMENT = re.compile(r"^[A-Za-z0-9_.\-]+$")


class SchemaError(ValueError):
    """A telemetry schema or channel is malformed (raised at start-up, never on the hot path)."""


@dataclass(frozen=True)
class Channel:
    """One scalar telemetry channel.

    entity_path: rerun entity path, absolute, e.g. "/vehicle/state/h_ft".
    label: series name shown in legends, e.g. "h".
    color: (r, g, b) or (r, g, b, a), each 0..255.
    unit: physical unit shown in the legend, e.g. "ft"; "" for dimensionless.
    """

    entity_path: str
    label: str
    color: tuple[int, ...]
    unit: str

    def __post_init__(self) -> None:
        path = self.entity_path
        if not isinstance(path, str) or not path.startswith("/") or path.endswith("/"):
            raise SchemaError(f"entity path must be absolute and not end in '/': {path!r}")
        for segment in path[1:].split("/"):
            if not _SEGMENT.match(segment):
                raise SchemaError(f"entity path {path!r}: bad segment {segment!r} "
                                  "(use letters, digits, '_', '-', '.')")
        if not isinstance(self.label, str) or not self.label.strip():
            raise SchemaError(f"{path}: label must be a non-empty string")
        if not isinstance(self.unit, str):
            raise SchemaError(f"{path}: unit must be a string ('' for dimensionless)")
        color = tuple(self.color)
        if len(color) not in (3, 4) or not all(isinstance(c, (int, np.integer)) and 0 <= c <= 255
                                                for c in color):
            raise SchemaError(f"{path}: color must be 3 or 4 ints in 0..255, got {self.color!r}")
        object.__setattr__(self, "color", tuple(int(c) for c in color))

    @property
    def display_name(self) -> str:
        """Legend text, e.g. "h [ft]" (just the label when unit is "")."""
        return f"{self.label} [{self.unit}]" if self.unit else self.label


class TelemetrySchema:
    """An ordered, immutable list of channels; column k of a row is channel k."""

    def __init__(self, channels: list[Channel] | tuple[Channel, ...]) -> None:
        channels = tuple(channels)
        if not channels:
            raise SchemaError("a telemetry schema needs at least one channel")
        seen: dict[str, int] = {}
        for k, ch in enumerate(channels):
            if not isinstance(ch, Channel):
                raise SchemaError(f"channel {k} is {type(ch).__name__}, expected Channel")
            if ch.entity_path in RESERVED_PATHS:
                raise SchemaError(f"{ch.entity_path} is written by the recorder itself")
            if ch.entity_path in seen:
                raise SchemaError(f"duplicate entity path {ch.entity_path} "
                                  f"(channels {seen[ch.entity_path]} and {k})")
            seen[ch.entity_path] = k
        self._channels = channels
        self._index = seen

    @classmethod
    def from_tuples(cls, rows: list[tuple]) -> "TelemetrySchema":
        """Build from (entity_path, label, color, unit) tuples."""
        return cls([Channel(*row) for row in rows])

    @property
    def channels(self) -> tuple[Channel, ...]:
        return self._channels

    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(ch.entity_path for ch in self._channels)

    def __len__(self) -> int:
        return len(self._channels)

    def __contains__(self, entity_path: object) -> bool:
        return entity_path in self._index

    def index(self, entity_path: str) -> int:
        """Column of `entity_path` in a row; raises SchemaError if the schema lacks it."""
        try:
            return self._index[entity_path]
        except KeyError:
            raise SchemaError(f"{entity_path} is not in the telemetry schema") from None

    def new_row(self) -> np.ndarray:
        """A fresh float64 row of NaN, one slot per channel (allocate once, reuse every tick)."""
        return np.full(len(self._channels), np.nan, dtype=np.float64)
