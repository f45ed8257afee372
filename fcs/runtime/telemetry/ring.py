"""Lock-free single-producer / single-consumer ring of telemetry rows, and a rate decimator.

The 1 kHz control thread is the only producer (`push`); the drain process (or, in tests, a
thread) is the only consumer (`drain`). `push` does no allocation beyond CPython's small-int
bookkeeping, takes no lock, makes no system call and never waits: when the ring is full the
row is DROPPED and counted.

Storage (`fcs.runtime.telemetry.ring_storage.RowStorage`, preallocated; process-local or a view into
the recorder's shared-memory block, `fcs.runtime.telemetry.shm_segment`; the index words and
the stamp guard are shared with the event ring, `fcs.runtime.telemetry.spsc`):
  values[capacity, 1 + n_channels] float64 - column 0 holds the cumulative count of rows dropped
                                              before this row (logged as /telemetry/dropped_rows),
                                              columns 1.. hold the schema's channels in order;
  t_sim_ns[capacity]  int64 - simulated time of the sample [ns];
  t_wall_ns[capacity] int64 - wall clock (time.time_ns()) when the sample was taken [ns];
  seq[capacity]       int64 - stamp: row number + 1 of the row last written to the slot;
  ctl (int64 words)         - HEAD (rows published), DROPPED, REJECTED by the producer;
                              TAIL (rows consumed) by the consumer, on its own cache line.

Memory-ordering argument (producer and consumer in DIFFERENT processes, no lock, no GIL shared):
  * Each index word has one writer: HEAD/DROPPED/REJECTED the producer, TAIL the consumer.
    They are aligned 8-byte words stored and loaded with single instructions, so a reader sees
    the old or the new value, never a torn one. The producer also keeps Python-int shadows of
    HEAD and of the last TAIL it saw, so the common push reads no shared word at all.
  * Publish: the producer writes the slot (values, times, drop count, stamp) and THEN stores
    HEAD. Consume: the consumer loads HEAD and THEN loads the slots below it; it copies them
    out and THEN stores TAIL; the producer loads TAIL before writing into a slot it frees.
    Every store/load here is a separate C call made by the interpreter (opaque to the C
    compiler, so it is not reordered at compile time).
  * On x86-64 (TSO) that program order is what the other core sees: stores become visible in
    order (no store-store reordering) and loads are not reordered with other loads or with
    later stores. So a consumer that sees HEAD = h sees the complete rows < h, and the
    producer never overwrites a slot whose TAIL release it has not seen.
  * A stale TAIL (smaller than the true one) only makes the producer drop a row that would
    have fitted, never overwrite an unconsumed one; a stale HEAD only makes the consumer read
    fewer rows, never an unwritten one.
  * On weakly ordered CPUs (ARM64, POWER) this does NOT hold: without release/acquire fences
    (which Python code cannot emit) the consumer may see HEAD before the row's stores. The
    per-row stamp is the cheap guard: the consumer checks seq[slot] == row + 1 for every row
    it copies; a row with a wrong stamp is left for the next drain (tens of ms later, far
    longer than any store-buffer delay), and if the stamp is still wrong then, it is skipped
    and counted (`torn`). The stamp shrinks the window but is not a formal guarantee there
    (the stamp itself can become visible before the values); a production port to such a
    CPU needs a small C helper with atomic release/acquire stores/loads. On x86-64 the
    guard never trips; if it does, something broke the single-producer rule or the memory.
"""
from __future__ import annotations

import numpy as np

from fcs.runtime.telemetry.ring_storage import C_HEAD, C_TAIL, RowStorage, private_row_storage
from fcs.runtime.telemetry.spsc import SpscRing


class TelemetryRing(SpscRing):
    """SPSC ring of rows; see the module docstring for the storage layout and ordering rules.

    storage: where the slots live (default: process-local arrays). `bind` moves the ring.
    The index state (control words, producer shadows, stamp guard) is `SpscRing`'s; this class
    adds the row slots and, per slot, a preallocated numpy view and memoryview of its row, so
    that push() never builds a view.
    """

    def __init__(self, n_channels: int, capacity: int = 4096,
                 storage: RowStorage | None = None) -> None:
        if int(n_channels) < 1:
            raise ValueError(f"n_channels must be >= 1, got {n_channels}")
        if int(capacity) < 2:
            raise ValueError(f"capacity must be >= 2 rows, got {capacity}")
        self.n_channels = int(n_channels)
        self._copyto = np.copyto
        self._seq_out: np.ndarray | None = None   # consumer scratch, allocated on first drain
        self._iota: np.ndarray | None = None
        super().__init__(capacity, storage)

    def _private_storage(self) -> RowStorage:
        return private_row_storage(self.n_channels, self.capacity)

    def _check_fits(self, storage: RowStorage) -> None:
        if storage.capacity != self.capacity or storage.values.shape[1] != 1 + self.n_channels:
            raise ValueError(f"storage of {storage.values.shape} does not fit a ring of "
                             f"{self.capacity} x {1 + self.n_channels}")

    def _bind_slots(self, storage: RowStorage) -> None:
        self.values = storage.values
        self.t_sim_ns = storage.t_sim_ns
        self.t_wall_ns = storage.t_wall_ns
        # Preallocated views so that push() never builds a view: numpy views for the general
        # copy, memoryviews for the fast raw copy of a float64 row (a third of the cost).
        self._rows = [storage.values[i, 1:] for i in range(self.capacity)]
        self._row_views = [memoryview(view) for view in self._rows]
        self._dropped_col = storage.values[:, 0]

    # ---- producer (hot path) -------------------------------------------------------------

    def push(self, t_sim_ns: int, t_wall_ns: int, values) -> bool:
        """Copy one row in; False (and counted) if the ring is full or the row is malformed.

        values: a float64 array (or sequence) of n_channels numbers. Pass a preallocated,
        contiguous float64 numpy array on the hot path (copied raw); anything else (a list,
        another dtype) goes through numpy's conversion, which is slower and may allocate.
        """
        head = self._head
        if head - self._tail_seen >= self.capacity and self._full(head):
            return False   # (the consumer's TAIL is read only when the ring seems full)
        slot = head & self._mask
        try:
            self._row_views[slot][:] = values   # contiguous float64 [n_channels]: memcpy
        except (ValueError, TypeError):         # anything else: numpy converts (or refuses)
            try:
                self._copyto(self._rows[slot], values)
            except (ValueError, TypeError, OverflowError):
                return self._reject()
        try:
            self.t_sim_ns[slot] = t_sim_ns
            self.t_wall_ns[slot] = t_wall_ns
        except (ValueError, TypeError, OverflowError):
            return self._reject()
        self._dropped_col[slot] = self.dropped
        head += 1
        self._seq_words[slot] = head
        self._head = head
        self._ctl[C_HEAD] = head  # publish: must stay the last store
        return True

    # ---- consumer ------------------------------------------------------------------------

    def drain(self, out_values: np.ndarray, out_t_sim_ns: np.ndarray,
              out_t_wall_ns: np.ndarray) -> int:
        """Move up to len(out_values) rows into the caller's preallocated arrays; return count.

        out_values must be [m, 1 + n_channels] float64; the time arrays [m] int64. Rows whose
        stamp is wrong end the block (see the module docstring); the rest comes next call.
        """
        ctl = self._ctl
        head = ctl[C_HEAD]  # acquire: read the index before the data
        tail = ctl[C_TAIL]
        n = min(head - tail, out_values.shape[0])
        if n <= 0:
            return 0
        if self._seq_out is None:
            self._seq_out = np.zeros(self.capacity, np.int64)
            self._iota = np.arange(1, self.capacity + 1, dtype=np.int64)
        seq = self._seq_out
        start = tail & self._mask
        first = min(n, self.capacity - start)
        out_values[:first] = self.values[start:start + first]
        out_t_sim_ns[:first] = self.t_sim_ns[start:start + first]
        out_t_wall_ns[:first] = self.t_wall_ns[start:start + first]
        seq[:first] = self._seq[start:start + first]
        rest = n - first
        if rest:
            out_values[first:n] = self.values[:rest]
            out_t_sim_ns[first:n] = self.t_sim_ns[:rest]
            out_t_wall_ns[first:n] = self.t_wall_ns[:rest]
            seq[first:n] = self._seq[:rest]
        seq[:n] -= tail
        bad = np.flatnonzero(seq[:n] != self._iota[:n])
        consumed = n
        if bad.size:
            n = int(bad[0])
            consumed = n + self._stamp_wrong(tail + n)   # wrong twice: given up, counted
        ctl[C_TAIL] = tail + consumed  # release the slots only after copying them out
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

    @property
    def last_offered_ns(self) -> int | None:
        """The last t_sim_ns asked about (None before the first)."""
        return None if self._last_ns == -(1 << 62) else self._last_ns
