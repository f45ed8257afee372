"""LatencyHistogram: exact stats, percentiles as bin upper bounds, under/overflow."""
import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fcs.runtime.executive.histogram import PENDING, LatencyHistogram


def test_exact_stats_and_percentiles():
    h = LatencyHistogram(n_bins=100, bin_ns=1000)
    for v in [1500, 2500, 2600, 9999, 10_000]:
        h.record(v)
    s = h.summary_us()
    assert s["count"] == 5 and s["min"] == 1.5 and s["max"] == 10.0
    assert h.mean_ns == (1500 + 2500 + 2600 + 9999 + 10_000) / 5
    assert s["mean"] == 5.32   # rounded to 1 ns in the summary
    assert h.percentile_ns(50) == 3000        # rank 3 -> bin [2, 3) us -> upper edge 3 us
    assert h.percentile_ns(99) == 10_000      # rank 5 -> bin [10, 11) us, clamped to max
    assert h.percentile_ns(0) == 2000         # rank 1 -> bin [1, 2) us -> upper edge 2 us
    json.dumps(s)


def test_percentile_zero_gives_first_bin_edge():
    h = LatencyHistogram(n_bins=10, bin_ns=1000)
    h.record(100)
    h.record(5000)
    assert h.percentile_ns(0) == 1000   # upper edge of the bin holding the smallest value


def test_underflow_and_overflow_use_exact_extremes():
    h = LatencyHistogram(n_bins=10, bin_ns=1000, lo_ns=5000)
    h.record(-7)
    h.record(4999)
    h.record(6000)
    h.record(15_000)
    h.record(99_000)
    s = h.summary_us()
    assert s["underflow"] == 2 and s["overflow"] == 2
    assert h.percentile_ns(1) == -7
    assert h.percentile_ns(100) == 99_000
    assert s["min"] == -0.007 and s["max"] == 99.0


def test_empty_and_reset():
    h = LatencyHistogram(10)
    assert h.summary_us()["p99"] is None and h.count == 0
    h.record(5)
    h.reset()
    assert h.count == 0 and h.max_ns is None and int(h.counts.sum()) == 0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=3_000_000), min_size=1, max_size=300),
       st.sampled_from([50.0, 90.0, 99.0, 100.0]))
def test_percentile_is_tight_upper_bound(values, p):
    h = LatencyHistogram(n_bins=2000, bin_ns=1000)
    for v in values:
        h.record(v)
    arr = np.sort(np.array(values))
    true = int(arr[max(1, int(np.ceil(p / 100 * len(arr)))) - 1])  # nearest-rank percentile
    got = h.percentile_ns(p)
    assert got >= true
    if true < 2_000_000:
        assert got - true <= 1000   # within one bin
    else:
        assert got == arr[-1]       # overflow reports the exact max
    assert h.min_ns == arr[0] and h.max_ns == arr[-1] and h.count == len(arr)


@pytest.mark.parametrize("first", [1, PENDING - 1, PENDING, PENDING + 5, 3 * PENDING])
def test_record_many_then_record_at_every_fill_level_of_the_pending_buffer(first):
    # record_many copies into the pending buffer; filling it exactly, or going past it, must leave room for
    # record() (a real-time run once stopped on an IndexError there) and lose nothing
    h = LatencyHistogram(n_bins=100, bin_ns=10)
    values = (np.arange(first, dtype=np.int64) * 7) % 1200
    h.record_many(values)
    h.record(55)
    h.record_many(np.array([5, 995], dtype=np.int64))
    everything = np.concatenate((values, [55, 5, 995]))
    assert h.count == len(everything)
    assert h.stats[1] == int(everything.sum())
    expect = np.bincount(np.clip(everything // 10 + 1, 0, 101), minlength=102)
    assert h.counts.tolist() == expect.tolist()
