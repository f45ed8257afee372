"""DirectionPipeline fault logic with a fake clock (ints, ns) and a recording sender (no sockets)."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_bridge.tools.faults.direction_pipeline import COUNTER_NAMES, DirectionPipeline, direction_rng
from sim_bridge.tools.faults.spec import LinkFaults

MS = 1_000_000


class Recorder:
    """Destination that keeps a copy of every datagram sent to it."""

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def __call__(self, datagram: memoryview) -> int:
        self.sent.append(bytes(datagram))
        return len(datagram)


def make(faults: LinkFaults, seed: int = 1, direction: str = "up", **kwargs) -> tuple[DirectionPipeline, Recorder]:
    recorder = Recorder()
    pipe = DirectionPipeline(faults, direction_rng(seed, direction), send=recorder, **kwargs)
    return pipe, recorder


def feed(pipe: DirectionPipeline, data: bytes, now_ns: int, since_origin_ns: int | None = None) -> None:
    """Receive ``data`` into the pipeline as the socket would, then release what is due."""
    pipe.rx_buffer()[: len(data)] = data
    pipe.on_datagram(len(data), now_ns, now_ns if since_origin_ns is None else since_origin_ns)
    pipe.release_due(now_ns)


def payload(seq: int, size: int = 48) -> bytes:
    return seq.to_bytes(4, "little") + bytes((seq + i) & 0xFF for i in range(size - 4))


def seq_of(data: bytes) -> int:
    return int.from_bytes(data[:4], "little")


def assert_conserved(pipe: DirectionPipeline) -> None:
    c = pipe.counters()
    dropped = sum(v for k, v in c.items() if k.startswith("dropped_")) + c["rejected_oversize"]
    assert c["received"] + c["duplicated"] == c["forwarded"] + c["send_errors"] + dropped + c["pending_copies"]


def test_transparent_pipeline_forwards_everything_unchanged_and_immediately():
    pipe, rec = make(LinkFaults())
    for seq in range(500):
        feed(pipe, payload(seq), now_ns=seq * MS)
        assert rec.sent[-1] == payload(seq)
    c = pipe.counters()
    assert c["received"] == c["forwarded"] == 500
    assert all(c[k] == 0 for k in COUNTER_NAMES if k not in ("received", "forwarded"))
    assert pipe.next_deadline_ns() is None


def test_outage_window_is_start_inclusive_end_exclusive_and_windows_merge():
    faults = LinkFaults(outages=((1.0, 0.5), (1.4, 0.2), (3.0, 1e-3)))  # merged: [1.0, 1.6), [3.0, 3.001)
    pipe, rec = make(faults)
    probes = {
        0: 999_999_999, 1: 1_000_000_000, 2: 1_599_999_999, 3: 1_600_000_000,
        4: 2_999_999_999, 5: 3_000_000_000, 6: 3_000_999_999, 7: 3_001_000_000,
    }
    for seq, since_ns in probes.items():
        feed(pipe, payload(seq), now_ns=since_ns + 123, since_origin_ns=since_ns)
    assert [seq_of(d) for d in rec.sent] == [0, 3, 4, 7]
    assert pipe.stats.dropped_outage == 4


def test_loss_decisions_are_seeded_and_do_not_shift_when_other_faults_change():
    def lost_seqs(faults: LinkFaults, seed: int) -> set[int]:
        pipe, rec = make(faults, seed=seed)
        for seq in range(5000):
            feed(pipe, payload(seq), now_ns=seq * MS)
        delivered = {seq_of(d) for d in rec.sent if len(d) >= 4}
        return set(range(5000)) - delivered

    base = lost_seqs(LinkFaults(loss=0.2), seed=11)
    assert base == lost_seqs(LinkFaults(loss=0.2), seed=11)
    assert base == lost_seqs(LinkFaults(loss=0.2, dup=0.5), seed=11)
    assert base != lost_seqs(LinkFaults(loss=0.2), seed=12)
    assert 5000 * 0.2 - 5 * 28.3 < len(base) < 5000 * 0.2 + 5 * 28.3  # binomial sd = 28.3


def test_up_and_down_generators_are_independent():
    up = direction_rng(5, "up").random(100)
    down = direction_rng(5, "down").random(100)
    assert not np.array_equal(up, down)
    assert np.array_equal(up, direction_rng(5, "up").random(100))


def test_reorder_swaps_adjacent_datagrams():
    pipe, rec = make(LinkFaults(reorder=1.0))
    for seq in range(6):
        feed(pipe, payload(seq), now_ns=seq * MS)
    # 0 held, 1 sent then 0; 2 held, 3 then 2; 4 held, 5 then 4.
    assert [seq_of(d) for d in rec.sent] == [1, 0, 3, 2, 5, 4]
    assert pipe.stats.reordered == 3 and pipe.stats.reorder_timeouts == 0


def test_reorder_hold_is_bounded():
    pipe, rec = make(LinkFaults(reorder=1.0, reorder_hold_ms=5.0))
    feed(pipe, payload(0), now_ns=100 * MS)
    assert rec.sent == [] and pipe.next_deadline_ns() == 105 * MS
    pipe.release_due(105 * MS - 1)
    assert rec.sent == []
    pipe.release_due(105 * MS)
    assert [seq_of(d) for d in rec.sent] == [0]
    assert pipe.stats.reorder_timeouts == 1 and pipe.stats.reordered == 0
    # A successor arriving after the bound does not overtake: the held one went first.
    feed(pipe, payload(1), now_ns=200 * MS)
    feed(pipe, payload(2), now_ns=211 * MS)  # 1 held at 200 ms, bound 205 ms passes before 2
    assert [seq_of(d) for d in rec.sent] == [0, 1]
    assert pipe.stats.reorder_timeouts == 2
    assert_conserved(pipe)


def test_fixed_delay_holds_until_due_and_reports_deadline():
    pipe, rec = make(LinkFaults(delay_ms=2.0))
    feed(pipe, payload(0), now_ns=10 * MS)
    feed(pipe, payload(1), now_ns=10 * MS + 500_000)
    assert rec.sent == []
    assert pipe.next_deadline_ns() == 12 * MS
    pipe.release_due(12 * MS - 1)
    assert rec.sent == []
    pipe.release_due(12 * MS)
    assert [seq_of(d) for d in rec.sent] == [0]
    pipe.release_due(13 * MS)
    assert [seq_of(d) for d in rec.sent] == [0, 1]
    assert pipe.stats.delayed == 2 and pipe.next_deadline_ns() is None


def test_jitter_stays_in_range_and_preserves_order():
    clock = {"now": 0}
    released: list[tuple[int, int]] = []  # (seq, release time ns)
    pipe = DirectionPipeline(LinkFaults(delay_ms=1.0, jitter_ms=3.0), direction_rng(1, "up"),
                             send=lambda d: released.append((seq_of(bytes(d)), clock["now"])))
    arrivals = []
    step_ns = 10_000
    for tick in range(40_000):  # 400 ms of fake time in 10 us steps
        clock["now"] = now = tick * step_ns
        if tick % 25 == 0 and len(arrivals) < 400:  # 4 kHz: faster than the jitter span
            seq = len(arrivals)
            arrivals.append(now)
            pipe.rx_buffer()[:48] = payload(seq)
            pipe.on_datagram(48, now, now)
        pipe.release_due(now)
    assert [seq for seq, _ in released] == list(range(400))
    delays = [t - arrivals[seq] for seq, t in released]
    assert min(delays) >= 1 * MS
    assert max(delays) < 4 * MS + step_ns  # order-preserving clamp never exceeds the latest due
    assert len({d // 100_000 for d in delays}) > 10  # really jittered, not a fixed delay


def test_corruption_flips_one_to_three_bits_or_truncates_to_a_prefix():
    pipe, rec = make(LinkFaults(corrupt=1.0), seed=3)
    originals = [payload(seq, size=40 + seq % 30) for seq in range(2000)]
    for seq, data in enumerate(originals):
        feed(pipe, data, now_ns=seq * MS)
    truncated = 0
    for original, got in zip(originals, rec.sent):
        if len(got) < len(original):
            truncated += 1
            assert 1 <= len(got) and got == original[: len(got)]
        else:
            diff = int.from_bytes(original, "little") ^ int.from_bytes(got, "little")
            assert 1 <= diff.bit_count() <= 3
    assert pipe.stats.corrupted == 2000 and pipe.stats.corrupted_truncated == truncated
    assert 0.25 * 2000 - 5 * 19.4 < truncated < 0.25 * 2000 + 5 * 19.4


def test_one_byte_datagram_is_bit_flipped_and_empty_datagram_passes():
    pipe, rec = make(LinkFaults(corrupt=1.0))
    for seq in range(50):
        feed(pipe, b"\x5a", now_ns=seq * MS)
    assert all(len(d) == 1 and d != b"\x5a" for d in rec.sent)
    feed(pipe, b"", now_ns=60 * MS)
    assert rec.sent[-1] == b"" and pipe.stats.corrupted == 50


def test_duplicates_are_sent_back_to_back():
    pipe, rec = make(LinkFaults(dup=0.3), seed=9)
    for seq in range(1000):
        feed(pipe, payload(seq), now_ns=seq * MS)
    seqs = [seq_of(d) for d in rec.sent]
    assert len(seqs) == 1000 + pipe.stats.duplicated
    doubles = [s for i, s in enumerate(seqs[1:]) if s == seqs[i]]
    assert len(doubles) == pipe.stats.duplicated and 200 < pipe.stats.duplicated < 400


def test_queue_full_oversize_no_peer_and_send_errors_are_counted():
    pipe, rec = make(LinkFaults(delay_ms=100.0), queue_capacity=4, max_datagram_bytes=64)
    for seq in range(6):
        feed(pipe, payload(seq), now_ns=seq)
    assert pipe.stats.dropped_queue_full == 2 and pipe.queued == 4
    feed(pipe, bytes(65), now_ns=10)
    assert pipe.stats.rejected_oversize == 1
    pipe.release_due(200 * MS)
    assert [seq_of(d) for d in rec.sent] == [0, 1, 2, 3]

    orphan, _ = make(LinkFaults())
    orphan.set_sender(None)
    feed(orphan, payload(0), now_ns=0)
    assert orphan.stats.dropped_no_peer == 1 and orphan.stats.forwarded == 0

    closed = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    closed.close()
    broken, _ = make(LinkFaults(dup=1.0))
    broken.set_sender(closed.send)  # a real socket send that fails with EBADF
    feed(broken, payload(0), now_ns=0)
    assert broken.stats.send_errors == 2 and broken.stats.forwarded == 0
    for p in (pipe, orphan, broken):
        assert_conserved(p)


@settings(max_examples=60, deadline=None)
@given(
    loss=st.floats(0, 1), dup=st.floats(0, 1), reorder=st.floats(0, 1), corrupt=st.floats(0, 1),
    delay_ms=st.floats(0, 5), jitter_ms=st.floats(0, 5), seed=st.integers(0, 2**32),
    gaps_us=st.lists(st.integers(0, 3000), min_size=1, max_size=300),
)
def test_every_datagram_is_accounted_for(loss, dup, reorder, corrupt, delay_ms, jitter_ms, seed, gaps_us):
    faults = LinkFaults(loss=loss, dup=dup, reorder=reorder, corrupt=corrupt, delay_ms=delay_ms,
                        jitter_ms=jitter_ms, outages=((0.05, 0.05),))
    pipe, rec = make(faults, seed=seed, queue_capacity=64)
    now = 0
    for seq, gap in enumerate(gaps_us):
        now += gap * 1000
        feed(pipe, payload(seq), now_ns=now)
        assert_conserved(pipe)
    pipe.release_due(now + 10**10)
    assert pipe.queued == 0 and pipe.pending_copies == 0
    assert_conserved(pipe)
    assert len(rec.sent) == pipe.stats.forwarded


def test_invalid_construction_is_refused():
    with pytest.raises(ValueError):
        DirectionPipeline(LinkFaults(), direction_rng(0, "up"), max_datagram_bytes=0)
    with pytest.raises(ValueError):
        DirectionPipeline(LinkFaults(), direction_rng(0, "up"), queue_capacity=0)
    with pytest.raises(ValueError):
        direction_rng(0, "sideways")
