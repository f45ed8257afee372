"""Cheap column objects for `RecordingStream.send_columns` (drain process only).

`rr.Scalars.columns(...)` and `rr.TimeColumn(...)` re-validate and re-describe their input on
every call (~80 us per entity on this machine). The drain process sends one block per entity
every ~50 ms, so it builds the Arrow arrays itself and hands them over through these two tiny
adapters, which satisfy rerun's `TimeColumnLike` / component-column protocols
(`timeline_name()`/`as_arrow_array()` and `component_descriptor()`/`as_arrow_array()`).

Every array handed to rerun owns fresh memory: rerun keeps a reference while its sink threads
encode the chunk, so a reused numpy buffer could be overwritten under it.
"""
from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr

SIM_TIMELINE = "sim_time"    # duration timeline: simulated time since the start of the run
WALL_TIMELINE = "wall_time"  # timestamp timeline: wall clock (UTC, ns since the Unix epoch)

_SCALARS = rr.Scalars.descriptor_scalars()


class ArrowTimeColumn:
    """A timeline column (rerun TimeColumnLike) from a ready Arrow array."""

    __slots__ = ("_name", "_array")

    def __init__(self, name: str, array: pa.Array) -> None:
        self._name = name
        self._array = array

    def timeline_name(self) -> str:
        return self._name

    def as_arrow_array(self) -> pa.Array:
        return self._array


class ArrowScalarColumn:
    """A `Scalars:scalars` component column: one scalar per row, as list<double>."""

    __slots__ = ("_array",)

    def __init__(self, array: pa.Array) -> None:
        self._array = array

    def component_descriptor(self):
        return _SCALARS

    def as_arrow_array(self) -> pa.Array:
        return self._array


class ScalarBlockBuilder:
    """Builds the Arrow pieces for one drained block of n rows (at most max_rows)."""

    def __init__(self, max_rows: int) -> None:
        self._offsets = pa.array(np.arange(max_rows + 1, dtype=np.int32))

    def time_columns(self, t_sim_ns: np.ndarray, t_wall_ns: np.ndarray
                     ) -> list[ArrowTimeColumn]:
        """Both timelines for a block; the inputs are copied (see module docstring)."""
        sim = pa.array(np.array(t_sim_ns, dtype=np.int64).view("timedelta64[ns]"),
                       type=pa.duration("ns"))
        wall = pa.array(np.array(t_wall_ns, dtype=np.int64).view("datetime64[ns]"),
                        type=pa.timestamp("ns"))
        return [ArrowTimeColumn(SIM_TIMELINE, sim), ArrowTimeColumn(WALL_TIMELINE, wall)]

    def scalar_column(self, values: np.ndarray) -> ArrowScalarColumn:
        """values: contiguous float64 [n] owned by the caller and not reused afterwards."""
        n = values.shape[0]
        offsets = self._offsets.slice(0, n + 1)
        return ArrowScalarColumn(pa.ListArray.from_arrays(offsets, pa.array(values)))
