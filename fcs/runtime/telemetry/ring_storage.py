"""Where a ring's slots and index words live: private arrays, or views into shared memory.

A ring (`TelemetryRing`, `EventLogRing`) does not own its memory; it is bound to a storage
object holding numpy arrays for the slots and a small block of int64 control words:

  ctl[C_HEAD]     rows published by the producer (monotonic, never wraps in practice: 2**63)
  ctl[C_DROPPED]  rows the producer refused because the ring was full
  ctl[C_REJECTED] rows the producer refused because they were malformed
  ctl[C_TAIL]     rows consumed by the consumer (on its own 64-byte cache line)

`ctl` is a `memoryview` cast to 'q' (int64): indexing it returns a plain Python int and a
store is one aligned 8-byte write, cheaper than numpy scalar indexing and never torn.
`seq[slot]` holds the row number + 1 of the row last written to that slot (the per-row
stamp checked by the consumer; see `fcs.runtime.telemetry.ring`).

`private_*_storage` allocate process-local arrays (tests, benchmark, before start());
`fcs.runtime.telemetry.shm_segment` builds the same objects over a shared-memory block.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CTL_WORDS = 16       # two 64-byte cache lines: producer words, then consumer words
C_HEAD = 0           # producer-owned
C_DROPPED = 1        # producer-owned
C_REJECTED = 2       # producer-owned
C_TAIL = 8           # consumer-owned


def round_up_pow2(n: int) -> int:
    """Smallest power of two >= n (n >= 1)."""
    p = 1
    while p < n:
        p <<= 1
    return p


def int64_words(array: np.ndarray) -> memoryview:
    """A 'q'-format memoryview over a contiguous int64 numpy array (indexing -> Python int)."""
    return memoryview(array).cast("B").cast("q")


@dataclass
class RowStorage:
    """Slots of a row ring: values[cap, 1 + n] float64, times [cap] int64, stamps [cap] int64."""

    ctl: memoryview
    values: np.ndarray
    t_sim_ns: np.ndarray
    t_wall_ns: np.ndarray
    seq: np.ndarray

    @property
    def capacity(self) -> int:
        return int(self.values.shape[0])


@dataclass
class EventStorage:
    """Slots of an event ring: code int32, value float64, times int64, stamps int64 ([cap])."""

    ctl: memoryview
    code: np.ndarray
    value: np.ndarray
    t_sim_ns: np.ndarray
    t_wall_ns: np.ndarray
    seq: np.ndarray

    @property
    def capacity(self) -> int:
        return int(self.code.shape[0])


def private_row_storage(n_channels: int, capacity: int) -> RowStorage:
    """Process-local storage for a row ring (capacity must already be a power of two)."""
    return RowStorage(ctl=int64_words(np.zeros(CTL_WORDS, np.int64)),
                      values=np.zeros((capacity, 1 + n_channels), np.float64),
                      t_sim_ns=np.zeros(capacity, np.int64), t_wall_ns=np.zeros(capacity, np.int64),
                      seq=np.zeros(capacity, np.int64))


def private_event_storage(capacity: int) -> EventStorage:
    """Process-local storage for an event ring (capacity must already be a power of two)."""
    return EventStorage(ctl=int64_words(np.zeros(CTL_WORDS, np.int64)),
                        code=np.zeros(capacity, np.int32), value=np.zeros(capacity, np.float64),
                        t_sim_ns=np.zeros(capacity, np.int64),
                        t_wall_ns=np.zeros(capacity, np.int64), seq=np.zeros(capacity, np.int64))


def copy_storage(src, dst) -> None:
    """Copy every slot array and control word of src into dst (same kind and capacity)."""
    names = ("values", "t_sim_ns", "t_wall_ns", "seq") if isinstance(src, RowStorage) else \
        ("code", "value", "t_sim_ns", "t_wall_ns", "seq")
    for name in names:
        np.copyto(getattr(dst, name), getattr(src, name))
    for k in range(CTL_WORDS):
        dst.ctl[k] = src.ctl[k]
