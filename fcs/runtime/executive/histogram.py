"""A fixed-bin histogram of integer nanosecond values with exact count/sum/min/max.

Used for compute times, intervals between starts, period error, and (by the lead) the
plant's sensor-to-actuator latency. All storage is two preallocated int64 numpy arrays;
`record()` writes them through memoryviews, so it creates no arrays and keeps nothing.

Bins: `n_bins` bins of `bin_ns` starting at `lo_ns`, plus an underflow bin (values < lo_ns)
and an overflow bin (values >= lo_ns + n_bins * bin_ns). `record()` only appends the value to a
preallocated buffer of PENDING values (one store and an index increment, about 0.1 us), and
`record_many()` copies an array into it (one numpy copy). The buffer is binned, with the exact
count/sum/min/max, when it is full and whenever the histogram is read (`counts`, `stats`, the
summaries): about ten numpy calls, whatever the number of values. Percentiles are read from the bins
as the upper edge of the bin holding the rank (an upper bound at bin resolution), clamped to
the exact min/max; a rank in the overflow bin reports the exact max.
"""
from __future__ import annotations

import numpy as np

_I64_MAX = np.iinfo(np.int64).max
_I64_MIN = np.iinfo(np.int64).min

# Layout of the stats array.
_COUNT, _SUM, _MIN, _MAX = 0, 1, 2, 3
PENDING = 4096  # values buffered between folds


class LatencyHistogram:
    """Histogram of int values [ns]: `lo_ns` first bin edge, `bin_ns` bin width, `n_bins` bins."""

    __slots__ = ("lo_ns", "bin_ns", "n_bins", "_counts", "_stats", "_hi_ns", "_last", "_pend", "_pm", "_n",
                 "_idx")

    def __init__(self, n_bins: int = 2000, bin_ns: int = 1000, lo_ns: int = 0) -> None:
        if int(n_bins) < 1 or int(bin_ns) < 1:
            raise ValueError(f"LatencyHistogram needs n_bins >= 1 and bin_ns >= 1, "
                             f"got {n_bins}, {bin_ns}")
        self.lo_ns = int(lo_ns)
        self.bin_ns = int(bin_ns)
        self.n_bins = int(n_bins)
        self._hi_ns = self.lo_ns + self.n_bins * self.bin_ns
        self._last = self.n_bins + 1
        # counts[0] underflow, counts[1..n_bins] bins, counts[n_bins+1] overflow
        self._counts = np.zeros(self.n_bins + 2, dtype=np.int64)
        self._stats = np.zeros(4, dtype=np.int64)
        self._pend = np.zeros(PENDING, dtype=np.int64)
        self._idx = np.zeros(PENDING, dtype=np.int64)   # scratch of the fold: nothing allocated there
        self._pm = memoryview(self._pend)
        self._n = 0
        self.reset()

    def reset(self) -> None:
        """Forget everything recorded (not for the hot path's inner loop, but allocation-free)."""
        self._n = 0
        self._counts[:] = 0
        self._stats[_COUNT] = 0
        self._stats[_SUM] = 0
        self._stats[_MIN] = _I64_MAX
        self._stats[_MAX] = _I64_MIN

    def record(self, value_ns: int) -> None:
        """Add one int value [ns]. Hot-path safe: one store into the preallocated buffer."""
        i = self._n
        self._pm[i] = value_ns
        i += 1
        self._n = i
        if i == PENDING:
            self._fold()

    def record_many(self, values: np.ndarray) -> None:
        """Add an int64 array of values [ns] (the perf counters' fold): copied into the pending buffer
        (one numpy copy, about 1 us), binned with it when it fills or the histogram is read; an array
        longer than the buffer is binned at once."""
        v = values if type(values) is np.ndarray and values.dtype == np.int64 else np.asarray(values, dtype=np.int64)
        k = v.size
        if k == 0:
            return
        i = self._n
        if i + k > PENDING:
            self._fold()
            i = 0
            if k > PENDING:
                self._bin(v.ravel(), np.empty(k, dtype=np.int64))
                return
        self._pend[i:i + k] = v
        self._n = i + k
        if i + k == PENDING:      # full: record() stores at _n
            self._fold()

    def _fold(self) -> None:
        """The buffered values into the bins and the exact count/sum/min/max."""
        n = self._n
        if n == 0:
            return
        self._bin(self._pend[:n], self._idx[:n])
        self._n = 0

    def _bin(self, v: np.ndarray, idx: np.ndarray) -> None:
        """Values `v` into the bins and the stats; `idx` is scratch of v's length."""
        st = self._stats
        st[_COUNT] += v.size
        st[_SUM] += int(v.sum())
        st[_MIN] = min(int(st[_MIN]), int(v.min()))
        st[_MAX] = max(int(st[_MAX]), int(v.max()))
        np.subtract(v, self.lo_ns, out=idx)
        np.floor_divide(idx, self.bin_ns, out=idx)
        np.add(idx, 1, out=idx)
        np.minimum(idx, self._last, out=idx)
        np.maximum(idx, 0, out=idx)
        np.add.at(self._counts, idx, 1)

    @property
    def counts(self) -> np.ndarray:
        """Counts per bin: [0] underflow, [1..n_bins] the bins, [n_bins+1] overflow (folded first)."""
        self._fold()
        return self._counts

    @property
    def stats(self) -> np.ndarray:
        """count, sum, min, max [ns] (folded first)."""
        self._fold()
        return self._stats

    # ---- reading (off the hot path) -------------------------------------------------------

    @property
    def count(self) -> int:
        return int(self.stats[_COUNT])

    @property
    def min_ns(self) -> int | None:
        return int(self.stats[_MIN]) if self.count else None

    @property
    def max_ns(self) -> int | None:
        return int(self.stats[_MAX]) if self.count else None

    @property
    def mean_ns(self) -> float | None:
        n = self.count
        return float(self.stats[_SUM]) / n if n else None

    def percentile_ns(self, p: float) -> int | None:
        """p in [0, 100]; upper bin edge of the bin holding rank ceil(p/100 * count) [ns]."""
        if not 0.0 <= p <= 100.0:
            raise ValueError(f"percentile must be in [0, 100], got {p}")
        n = self.count
        if n == 0:
            return None
        lo, hi = int(self.stats[_MIN]), int(self.stats[_MAX])
        rank = max(1, int(np.ceil(p / 100.0 * n)))
        idx = int(np.searchsorted(np.cumsum(self.counts), rank))
        if idx == 0:
            return lo
        if idx == self._last:
            return hi
        edge = self.lo_ns + idx * self.bin_ns  # upper edge of bin idx (1-based)
        return min(max(edge, lo), hi)

    def summary_us(self) -> dict:
        """Plain JSON-able dict in microseconds: count, min, mean, p50, p99, max, under/overflow."""
        def us(v):
            return None if v is None else round(v / 1000.0, 3)
        return {
            "count": self.count,
            "min": us(self.min_ns),
            "mean": us(self.mean_ns),
            "p50": us(self.percentile_ns(50.0)),
            "p99": us(self.percentile_ns(99.0)),
            "max": us(self.max_ns),
            "underflow": int(self.counts[0]),
            "overflow": int(self.counts[self._last]),
        }

    def bin_edges_us(self) -> np.ndarray:
        """Edges [us] of the in-range bins (n_bins + 1 values), for plotting."""
        return (self.lo_ns + self.bin_ns * np.arange(self.n_bins + 1)) / 1000.0
