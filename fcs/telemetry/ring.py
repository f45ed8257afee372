"""Lock-free single-producer / single-consumer ring of telemetry rows, and a rate decimator.

The 1 kHz control thread is the only producer (`push`); the recorder's drain thread is the only
consumer (`drain`). `push` does no allocation beyond CPython's small-int bookkeeping, takes no
lock, and never waits: when the ring is full the row is DROPPED and counted.

Storage (all preallocated at construction):
  values[capacity, 1 + n_channels] float64 - column 0 holds the cumulative count of rows dropped
                                              before this row (logged as /telemetry/dropped_rows),
                                              columns 1.. hold the schema's channels in order;
  t_sim_ns[capacity]  int64 - simulated time of the sample [ns];
  t_wall_ns[capacity] int64 - wall clock (time.time_ns()) when the sample was taken [ns].

Memory-ordering argument (CPython with the GIL; free-threaded builds are NOT supported):
  * `_head` (rows published) is written only by the producer, `_tail` (rows consumed) only by
    the consumer. A store of a Python int attribute is a single pointer swap made while holding
    the GIL, so the other thread sees either the old or the new value, never a torn one.
  * The producer writes a row's slots, THEN stores `_head = head + 1`. The consumer reads
    `_head`, THEN copies slots below it. Every hand-over of the GIL between the threads is a
    mutex release/acquire pair, i.e. a full memory barrier, so a consumer that observes the new
    `_head` also observes every store the producer made before it. (If numpy releases the GIL
    inside a large copy, `_head` is still only stored after the copy has returned.)
  * The producer only writes slot `head % capacity` after checking `head - _tail < capacity`;
    a stale `_tail` is smaller than the true one, so the check is conservative: it may drop a
    row that would have fitted, never overwrite an unconsumed one. Symmetrically, a stale
    `_head` makes the consumer read fewer rows, never an unwritten one.
"""
from __future__ import annotations

import numpy as np


def _round_up_pow2(n: int) -> int:
    p = 1
    while p < n:
        p <<= 1
    return p


class TelemetryRing:
    """SPSC ring of rows; see the module docstring for the storage layout and ordering rules."""

    def __init__(self, n_channels: int, capacity: int = 4096) -> None:
        if int(n_channels) < 1:
            raise ValueError(f"n_channels must be >= 1, got {n_channels}")
        if int(capacity) < 2:
            raise ValueError(f"capacity must be >= 2 rows, got {capacity}")
        self.n_channels = int(n_channels)
        self.capacity = _round_up_pow2(int(capacity))
        self._mask = self.capacity - 1
        self.values = np.zeros((self.capacity, 1 + self.n_channels), dtype=np.float64)
        self.t_sim_ns = np.zeros(self.capacity, dtype=np.int64)
        self.t_wall_ns = np.zeros(self.capacity, dtype=np.int64)
        # Preallocated views so that push() never builds a slice object or a view.
        self._rows = [self.values[i, 1:] for i in range(self.capacity)]
        self._dropped_col = self.values[:, 0]
        self._copyto = np.copyto
        self._head = 0      # producer-owned: rows published so far
        self._tail = 0      # consumer-owned: rows consumed so far
        self.dropped = 0    # producer-owned: rows refused because the ring was full
        self.rejected = 0   # producer-owned: rows refused because the input was malformed

    # ---- producer (hot path) -------------------------------------------------------------

    def push(self, t_sim_ns: int, t_wall_ns: int, values) -> bool:
        """Copy one row in; False (and counted) if the ring is full or the row is malformed.

        values: a float64 array (or sequence) of n_channels numbers. Pass a preallocated numpy
        array on the hot path; a Python list is converted, which allocates.
        """
        head = self._head
        if head - self._tail >= self.capacity:
            self.dropped += 1
            return False
        slot = head & self._mask
        try:
            self._copyto(self._rows[slot], values)
            self.t_sim_ns[slot] = t_sim_ns
            self.t_wall_ns[slot] = t_wall_ns
        except (ValueError, TypeError, OverflowError):
            self.rejected += 1
            return False
        self._dropped_col[slot] = self.dropped
        self._head = head + 1  # publish: must stay the last store
        return True

    # ---- consumer (drain thread) ---------------------------------------------------------

    def pending(self) -> int:
        """Rows published but not yet drained (a snapshot)."""
        return self._head - self._tail

    @property
    def pushed(self) -> int:
        """Rows accepted since construction."""
        return self._head

    def drain(self, out_values: np.ndarray, out_t_sim_ns: np.ndarray,
              out_t_wall_ns: np.ndarray) -> int:
        """Move up to len(out_values) rows into the caller's preallocated arrays; return count.

        out_values must be [m, 1 + n_channels] float64; the time arrays [m] int64.
        """
        head = self._head  # acquire: read the index before the data
        tail = self._tail
        n = min(head - tail, out_values.shape[0])
        if n <= 0:
            return 0
        start = tail & self._mask
        first = min(n, self.capacity - start)
        out_values[:first] = self.values[start:start + first]
        out_t_sim_ns[:first] = self.t_sim_ns[start:start + first]
        out_t_wall_ns[:first] = self.t_wall_ns[start:start + first]
        rest = n - first
        if rest:
            out_values[first:n] = self.values[:rest]
            out_t_sim_ns[first:n] = self.t_sim_ns[:rest]
            out_t_wall_ns[first:n] = self.t_wall_ns[:rest]
        self._tail = tail + n  # release the slots only after copying them out
        return n


class Decimator:
    """Accepts samples on a grid of simulated time: one per period_ns (e.g. 100 Hz of 1 kHz).

    Grid-aligned (accepts the first sample at or after each multiple of the period) so that two
    processes decimating the same simulated clock keep the same instants. A jump backwards in
    simulated time (a reset) re-arms the grid. rate_hz >= the loop rate keeps every sample.
    """

    __slots__ = ("period_ns", "_next_ns", "_last_ns", "_kept_ns")

    def __init__(self, rate_hz: float = 100.0) -> None:
        rate_hz = float(rate_hz)
        if not rate_hz > 0.0 or rate_hz != rate_hz or rate_hz == float("inf"):
            raise ValueError(f"telemetry rate must be a finite positive number of Hz, got {rate_hz}")
        self.period_ns = max(1, round(1e9 / rate_hz))
        self._next_ns = -(1 << 62)
        self._last_ns = -(1 << 62)
        self._kept_ns = -(1 << 62)

    def due(self, t_sim_ns: int) -> bool:
        """True if the sample at t_sim_ns should be kept (asking twice for one t is fine)."""
        if t_sim_ns == self._kept_ns:
            return True
        if t_sim_ns >= self._next_ns or t_sim_ns < self._last_ns:
            self._next_ns = t_sim_ns - t_sim_ns % self.period_ns + self.period_ns
            self._last_ns = t_sim_ns
            self._kept_ns = t_sim_ns
            return True
        self._last_ns = t_sim_ns
        return False
