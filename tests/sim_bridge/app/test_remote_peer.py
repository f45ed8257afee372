"""The plant's link to a flight computer on another machine (issue 21), over real UDP on 127.0.0.1: the
TIMESYNC answer carries the request's kernel arrival time (the offset's upper bound), and a flight computer
whose wall clock is behind (its signing timestamps look old) is refused with the reason said once."""
from __future__ import annotations

import time

from fcs.icd import reasons as R
from fcs.icd.codec import fcs_codec
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.endpoint import UdpEndpoint
from fcs.icd.signing import SigningClock
from fcs.icd.standard import heartbeat, timesync_request
from fcs.runtime.executive.clock import monotonic_ns
from sim_bridge.app.fcs_link import FcsLink

KEY = bytes(range(3, 35))
D = load_dialect()


def _drain_until(link: FcsLink, cond, seconds: float = 5.0) -> None:
    deadline = time.monotonic() + seconds
    while not cond() and time.monotonic() < deadline:
        n = link.ep.recv_wait(0.05)
        if n >= 0:
            link.handle(n)


def test_the_timesync_answer_is_the_kernel_arrival_time_of_the_request_not_when_it_was_read():
    link = FcsLink(KEY, ("127.0.0.1", 0))
    fcs = UdpEndpoint(0, peer=link.ep.address, rx_timestamps=True)
    enc, rx = fcs_codec(KEY)
    try:
        fcs.send(enc.encode_message(heartbeat(D)))
        _drain_until(link, lambda: link.connected)
        ts1 = monotonic_ns()
        fcs.send(enc.encode_message(timesync_request(D, ts1)))
        time.sleep(0.05)                   # the plant reads it 50 ms late (a busy cycle): tc1 must not say so
        before_read = monotonic_ns()
        _drain_until(link, lambda: fcs.pending())
        n = fcs.recv_wait(1.0)
        assert rx.decode(fcs.rx_buf, n, None) == R.OTHER
        reply = rx.other_message()
        assert reply.get_type() == "TIMESYNC" and reply.ts1 == ts1
        assert ts1 < reply.tc1 < before_read, (reply.tc1 - ts1) / 1e3     # arrived long before it was read
        assert reply.tc1 - ts1 < 20_000_000                               # within 20 ms of sending (loopback)
    finally:
        fcs.close()
        link.close()


def test_a_flight_computer_whose_wall_clock_is_behind_is_refused_and_the_plant_says_why_once():
    lines = []
    link = FcsLink(KEY, ("127.0.0.1", 0), log=lines.append)
    fcs = UdpEndpoint(0, peer=link.ep.address)
    behind = SigningClock(wall_ns=lambda: time.time_ns() - 300 * 10**9)       # 5 minutes behind
    enc, _ = fcs_codec(KEY, clock=behind)
    try:
        for _ in range(5):
            fcs.send(enc.encode_message(heartbeat(D)))
        _drain_until(link, lambda: link.rx.counts[R.REPLAY] >= 5)
        assert not link.connected and link.rx.counts[R.REPLAY] == 5 and link.replays_before_connect == 5
        assert len(lines) == 1 and "wall clock is behind" in lines[0], lines
        behind_s = float(lines[0].split("signed with this key ")[1].split(" s before")[0])
        assert 235.0 <= behind_s <= 245.0     # 300 s behind, of which the new-stream window forgives 60 s
        assert link.summary()["replays_before_connect"] == 5
    finally:
        fcs.close()
        link.close()
