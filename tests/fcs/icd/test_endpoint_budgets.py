"""The endpoint under floods, over real UDP sockets on 127.0.0.1: read budgets, the kernel's peer-only
filter, kernel drops counted per socket, per-source counts and the flood watch. Bounded in count."""
from __future__ import annotations

import time

from fcs.icd import flood
from fcs.icd.endpoint import NONE, RX_PER_CYCLE, UdpEndpoint

WAIT_S = 2.0


def _wait_queued(ep: UdpEndpoint, n_min: int) -> None:
    """Until the kernel has queued (or dropped) what was sent: loopback delivery is immediate, but
    a loaded machine may run the softirq late."""
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline and not ep.pending():
        time.sleep(0.001)
    assert ep.pending() or n_min == 0


def test_drain_reads_at_most_its_budget_and_the_rest_waits_in_the_kernel():
    with UdpEndpoint(0) as rx, UdpEndpoint(0, peer=None) as tx:
        tx.set_peer(rx.address)
        for i in range(100):
            assert tx.send(b"d%03d" % i)
        _wait_queued(rx, 1)
        got = []
        assert rx.drain(lambda n: got.append(bytes(rx.rx_buf[:n])), budget=RX_PER_CYCLE) == RX_PER_CYCLE
        assert rx.budget_exhausted == 1 and got[0] == b"d000"
        while len(got) < 100:  # the next cycles take the rest, in order, nothing lost
            rx.drain(lambda n: got.append(bytes(rx.rx_buf[:n])))
        assert got == [b"d%03d" % i for i in range(100)]
        assert rx.drain(lambda n: None) == 0 and rx.budget_exhausted == 3
        assert rx.sources == {tx.address: 100} and rx.others_in == 100  # no peer yet: all "others"


def test_the_peer_only_filter_drops_other_sources_in_the_kernel_and_counts_them():
    with UdpEndpoint(0) as rx, UdpEndpoint(0) as peer, UdpEndpoint(0) as foe:
        peer.set_peer(rx.address)
        foe.set_peer(rx.address)
        rx.set_peer(peer.address)
        assert rx.restrict_to_peer(True) and rx.filtering and not rx.restrict_to_peer(True)  # a change only
        for _ in range(500):
            foe.send(b"junk")
        peer.send(b"real")
        assert rx.recv_wait(WAIT_S) == 4 and rx.rx_buf[:4] == b"real"
        assert rx.recv_nowait() == NONE  # the junk never took a place in the queue
        assert rx.kernel_drops == 500 and rx.read_kernel_drops() == 500
        assert rx.restrict_to_peer(False) and not rx.filtering  # every source again
        foe.send(b"heard")
        assert rx.recv_wait(WAIT_S) == 5 and rx.last_source == foe.address and rx.others_in == 1


def test_a_full_queue_drops_in_the_kernel_and_every_datagram_is_read_or_counted():
    with UdpEndpoint(0, rcvbuf_bytes=16 * 1024) as rx, UdpEndpoint(0) as tx:
        tx.set_peer(rx.address)
        sent = 2000
        for i in range(sent):
            tx.send(b"x" * 40)
        _wait_queued(rx, 1)
        read = rx.drain_at_close()
        drops = rx.read_kernel_drops()
        assert drops > 0 and read + drops == sent
        assert rx.summary()["kernel_drops"] == drops and rx.read_at_close == read


def test_recv_wait_keeps_its_deadline_while_foreign_datagrams_arrive():
    """A locked peer skips foreign datagrams without decoding them; a stream of them never extends
    the wait (the lockstep plant resends on its deadline)."""
    with UdpEndpoint(0, lock_peer=True) as rx, UdpEndpoint(0) as peer, UdpEndpoint(0) as foe:
        rx.set_peer(peer.address)
        rx.restrict_to_peer(False)  # no kernel filter here: the process itself must skip them
        foe.set_peer(rx.address)
        for _ in range(200):
            foe.send(b"junk")
        t0 = time.monotonic()
        assert rx.recv_wait(0.05) == NONE
        assert time.monotonic() - t0 < 0.05 + 1.0  # bound only; the wait itself is 50 ms
        assert rx.foreign_in == 200 and rx.datagrams_in == 0


def test_the_flood_watch_warns_once_then_throttled_and_says_when_it_ends(monkeypatch):
    clock = {"t": 100.0}
    monkeypatch.setattr(flood.time, "monotonic", lambda: clock["t"])
    with UdpEndpoint(0) as rx, UdpEndpoint(0) as peer, UdpEndpoint(0) as foe:
        rx.set_peer(peer.address)
        rx.restrict_to_peer(True)
        peer.set_peer(rx.address)
        foe.set_peer(rx.address)
        watch = flood.FloodMonitor(rx, threshold_hz=200.0)
        verdicts = []
        for second in range(14):
            n = 300 if second < 12 else 0   # 300/s of junk for 12 s, then quiet
            for _ in range(n):
                foe.send(b"junk")
            peer.send(b"tick")               # the peer talks: its datagram brings the drop count
            assert rx.recv_wait(WAIT_S) == 4
            clock["t"] += 1.0
            verdicts.append(watch.update())
            if second == 0:
                assert "300 unwanted datagrams/s" in watch.describe() and watch.kernel_drop_hz == 300.0
        assert verdicts[0] == flood.FLOOD_START and verdicts.count(flood.FLOOD_ONGOING) == 1
        assert verdicts[12] == flood.FLOOD_END and verdicts[13] == flood.QUIET
        assert watch.episodes == 1 and watch.peak_hz == 300.0 and watch.summary()["episodes"] == 1
