"""Ring buffer and decimator: ordering, wrap-around, drop/reject accounting, no allocation."""
import sys
import threading
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fcs.runtime.telemetry.ring import Decimator, TelemetryRing


def _out(ring, m=None):
    m = m or ring.capacity
    return (np.zeros((m, 1 + ring.n_channels)), np.zeros(m, np.int64), np.zeros(m, np.int64))


def test_push_drain_keeps_order_across_wraparound():
    ring = TelemetryRing(3, capacity=8)
    vals, ts, tw = _out(ring)
    expected = []
    for i in range(21):  # several wraps with partial drains
        assert ring.push(i * 10, i * 10 + 1, np.array([i, -i, 0.5 * i]))
        expected.append(i)
        if i % 3 == 2:
            n = ring.drain(vals, ts, tw)
            got = list(ts[:n] // 10)
            assert got == expected[:n]
            assert list(vals[:n, 1]) == [float(x) for x in got]
            assert list(vals[:n, 2]) == [-float(x) for x in got]
            assert list(tw[:n]) == [x * 10 + 1 for x in got]
            expected = expected[n:]
    assert ring.dropped == 0 and ring.rejected == 0


def test_full_ring_drops_and_counts_and_stamps_the_count_on_next_row():
    ring = TelemetryRing(1, capacity=4)
    for i in range(10):
        ring.push(i, i, np.array([float(i)]))
    assert ring.pushed == 4 and ring.dropped == 6
    vals, ts, tw = _out(ring)
    assert ring.drain(vals, ts, tw) == 4
    assert list(vals[:4, 1]) == [0.0, 1.0, 2.0, 3.0]
    assert list(vals[:4, 0]) == [0.0, 0.0, 0.0, 0.0]  # no drops before these rows
    assert ring.push(100, 100, np.array([7.0]))
    ring.drain(vals, ts, tw)
    assert vals[0, 0] == 6.0  # dropped_rows column carries the cumulative count


def test_malformed_rows_are_rejected_and_counted_not_raised():
    ring = TelemetryRing(3, capacity=4)
    assert not ring.push(0, 0, np.zeros(5))          # wrong length
    assert not ring.push(0, 0, ["a", "b", "c"])      # not numbers
    assert not ring.push(2**70, 0, np.zeros(3))      # time does not fit int64
    assert ring.rejected == 3 and ring.pushed == 0
    assert ring.push(1, 1, [1.0, 2.0, 3.0])           # a plain list is accepted
    assert ring.pushed == 1


def test_capacity_rounds_up_to_power_of_two_and_rejects_nonsense():
    assert TelemetryRing(2, capacity=5).capacity == 8
    with pytest.raises(ValueError):
        TelemetryRing(0, capacity=8)
    with pytest.raises(ValueError):
        TelemetryRing(2, capacity=1)


def _traced_push_bytes(ring, row, first, n_warm, n):
    """(peak, lasting) bytes Python allocated over n pushes from row number first + n_warm, after
    n_warm warm-up pushes under tracing."""
    tracemalloc.start()
    try:
        for i in range(first, first + n_warm):
            ring.push(i, i, row)
        tracemalloc.reset_peak()
        base, _ = tracemalloc.get_traced_memory()
        for i in range(first + n_warm, first + n_warm + n):
            ring.push(i, i, row)
        current, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak - base, current - base


def test_push_retains_no_memory_and_builds_no_row_sized_temporaries():
    ring = TelemetryRing(64, capacity=1 << 15)
    row = np.ones(64)
    for i in range(200):  # warm up caches of small ints / method lookups
        ring.push(i, i, row)
    before = sys.getallocatedblocks()
    for i in range(200, 20200):
        ring.push(i, i, row)
    grown = sys.getallocatedblocks() - before
    assert ring.pushed == 20200
    assert grown < 100, f"push kept {grown} new memory blocks for 20000 rows"
    # Peak transient Python allocation over many pushes: only small ints, far below the
    # 512+ bytes a temporary copy of a 64-float row (or a slice view plus copy) would need.
    peak, _ = _traced_push_bytes(ring, row, 20200, 200, 10000)
    assert peak < 400, f"push needed {peak} bytes of temporaries"


@settings(max_examples=60, deadline=None)
@given(ops=st.lists(st.one_of(st.integers(1, 9), st.just(0)), min_size=1, max_size=200),
       cap=st.sampled_from([2, 4, 8, 16]))
def test_accounting_invariants_under_any_push_drain_interleaving(ops, cap):
    """op k>0: push k rows; op 0: drain up to 3 rows. Nothing is lost or duplicated."""
    ring = TelemetryRing(1, capacity=cap)
    vals, ts, tw = _out(ring, 3)
    offered = 0
    drained = []
    for op in ops:
        if op == 0:
            n = ring.drain(vals, ts, tw)
            drained += list(ts[:n])
        else:
            for _ in range(op):
                ring.push(offered, 0, [float(offered)])
                offered += 1
    assert ring.pushed + ring.dropped == offered
    assert len(drained) + ring.pending() == ring.pushed
    assert drained == sorted(set(drained))  # FIFO, no duplicates
    assert ring.pending() <= ring.capacity


def test_concurrent_producer_consumer_lose_nothing_they_accepted():
    ring = TelemetryRing(2, capacity=64)
    n_rows = 50_000
    got = []

    def consume():
        vals, ts, tw = _out(ring)
        while len(got) + ring.dropped < n_rows or ring.pending():
            n = ring.drain(vals, ts, tw)
            for k in range(n):
                assert vals[k, 1] == ts[k] and vals[k, 2] == -ts[k]  # rows never torn
            got.extend(ts[:n].tolist())

    th = threading.Thread(target=consume)
    th.start()
    row = np.zeros(2)
    for i in range(n_rows):
        row[0] = i
        row[1] = -i
        ring.push(i, i, row)
    th.join(timeout=60)
    assert not th.is_alive()
    assert len(got) == ring.pushed and len(got) + ring.dropped == n_rows
    assert got == sorted(got)


def test_decimator_keeps_exactly_one_sample_per_period_on_the_grid():
    dec = Decimator(100.0)  # 100 Hz from a 1 kHz loop
    kept = [i for i in range(3000) if dec.due(i * 1_000_000)]
    assert len(kept) == 300
    assert kept[:3] == [0, 10, 20]


def test_decimator_full_rate_backwards_reset_and_idempotent_due():
    dec = Decimator(1000.0)
    assert all(dec.due(i * 1_000_000) for i in range(100))
    dec = Decimator(100.0)
    assert dec.due(5_000_000) and dec.due(5_000_000)  # asking twice for one t is fine
    assert not dec.due(6_000_000)
    assert dec.due(10_000_000)
    assert dec.due(0)  # simulated clock reset: re-armed
    assert not dec.due(1_000_000)


@pytest.mark.parametrize("bad", [0.0, -5.0, float("nan"), float("inf")])
def test_decimator_rejects_bad_rates(bad):
    with pytest.raises(ValueError):
        Decimator(bad)


# ---- shared-memory storage and the per-row stamp guard ---------------------------------------

def _segments(n_channels=2, cap=8, ecap=4):
    from fcs.runtime.telemetry.shm_segment import SegmentLayout, TelemetrySegment

    layout = SegmentLayout(n_channels, cap, ecap, 1)
    made = TelemetrySegment.create(layout)
    return made, TelemetrySegment.attach(made.name, layout)


def _release(made, attached, *rings):
    for ring in rings:
        ring.detach(copy=False)
    assert attached.close() and made.close()
    assert made.unlink() and not made.unlink()  # second unlink: already gone, no error


def test_rows_pushed_into_shared_memory_are_drained_by_another_mapping():
    made, attached = _segments()
    producer = TelemetryRing(2, 8, storage=made.rows)
    consumer = TelemetryRing(2, 8, storage=attached.rows)
    for i in range(11):
        producer.push(i, 100 + i, np.array([i, -i]))
    assert producer.dropped == 3 and consumer.counts() == (8, 3, 0)
    vals, ts, tw = _out(consumer)
    assert consumer.drain(vals, ts, tw) == 8
    assert list(ts) == list(range(8)) and list(tw) == [100 + i for i in range(8)]
    assert list(vals[:, 2]) == [-float(i) for i in range(8)]
    assert producer.pending() == 0 and producer.push(11, 0, np.zeros(2))  # slots were freed
    _release(made, attached, producer, consumer)


def test_a_row_with_a_wrong_stamp_waits_one_drain_then_is_skipped_and_counted():
    made, attached = _segments()
    producer = TelemetryRing(2, 8, storage=made.rows)
    consumer = TelemetryRing(2, 8, storage=attached.rows)
    for i in range(4):
        producer.push(i, i, np.array([i, i]))
    vals, ts, tw = _out(consumer)
    seq = made.rows.seq
    seq[1] = 0                                   # row 1 "not visible yet"
    assert consumer.drain(vals, ts, tw) == 1 and ts[0] == 0
    seq[1] = 2                                   # it became visible: delivered, nothing lost
    assert consumer.drain(vals, ts, tw) == 3 and list(ts[:3]) == [1, 2, 3]
    assert consumer.torn == 0
    producer.push(4, 4, np.array([4, 4]))
    producer.push(5, 5, np.array([5, 5]))
    seq[4] = 99                                  # row 4 stays wrong
    assert consumer.drain(vals, ts, tw) == 0     # first sighting: wait
    assert consumer.drain(vals, ts, tw) == 0 and consumer.torn == 1   # second: skip, count
    assert consumer.drain(vals, ts, tw) == 1 and ts[0] == 5           # the rest flows
    _release(made, attached, producer, consumer)


def test_event_stamp_guard_and_shared_event_ring():
    from fcs.runtime.telemetry.events import EventLogRing

    made, attached = _segments(ecap=4)
    producer = EventLogRing(4, made.events[0])
    consumer = EventLogRing(4, attached.events[0])
    out = [np.zeros(4, np.int32), np.zeros(4), np.zeros(4, np.int64), np.zeros(4, np.int64)]
    for i in range(3):
        assert producer.push(7 + i, 0.5 * i, i, i)
    made.events[0].seq[0] = 0
    assert consumer.drain(*out) == 0 and consumer.drain(*out) == 0 and consumer.torn == 1
    assert consumer.drain(*out) == 2 and list(out[0][:2]) == [8, 9]
    _release(made, attached, producer, consumer)


def test_push_into_shared_memory_allocates_nothing_lasting():
    from fcs.runtime.telemetry.shm_segment import SegmentLayout, TelemetrySegment

    layout = SegmentLayout(64, 1 << 15, 4, 1)
    seg = TelemetrySegment.create(layout)
    ring = TelemetryRing(64, 1 << 15, storage=seg.rows)
    row = np.ones(64)
    for i in range(200):
        ring.push(i, i, row)
    peak, lasting = _traced_push_bytes(ring, row, 200, 200, 20000)
    assert ring.pushed == 20400 and ring.counts()[0] == 20400
    assert peak < 400 and lasting < 200, (peak, lasting)
    ring.detach(copy=False)
    assert seg.close() and seg.unlink()
