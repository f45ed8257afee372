"""Lockstep cannot livelock: the plant resends a sample on the step's own deadline (every resend_ms since
it was sent), however many other datagrams arrive meanwhile. A lost command under a continuous flood
of junk at the plant's port is asked for again and comes; before, the plant resent only after 5 ms of
silence, which a flood never leaves. Real sockets on 127.0.0.1; bounded in count and time."""
from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import pytest

from fcs.icd import reasons as R
from fcs.icd.codec import fcs_codec
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.endpoint import UdpEndpoint
from fcs.icd.standard import heartbeat
from fcs.law.records import SensorSample
from fcs.runtime.executive.clock import MonotonicClock
from flooder import Flooder
from hostile import command
from sim_bridge.app.fcs_link import FcsLink
from sim_bridge.app.loops import _await_command
from sim_bridge.app.node import PlantNode
from sim_bridge.plant.scenario import load_plant_scenario

KEY = bytes(range(50, 82))
D = load_dialect()


@pytest.mark.process  # the flood comes from a process of its own
def test_a_lost_command_is_asked_for_again_on_its_deadline_during_a_flood(tmp_path):
    link = FcsLink(KEY, ("127.0.0.1", 0))
    node = PlantNode(load_plant_scenario("fig2", 1.0), link, MonotonicClock(), features=("link",))
    fcs = UdpEndpoint(0, peer=link.ep.address)
    enc, rx = fcs_codec(KEY)
    stop = threading.Event()
    flooder = None
    answered = [0]

    def flight_computer() -> None:  # loses the first sample's answer, answers every resent one (as the real one)
        sample = SensorSample()
        while not stop.is_set():
            n = fcs.recv_wait(0.05)
            r = rx.decode(fcs.rx_buf, n, sample) if n >= 0 else -1
            if r == R.DUPLICATE and sample.step == 0:
                fcs.send(enc.encode_command(command(0)))
                answered[0] += 1

    try:
        fcs.send(enc.encode_message(heartbeat(D)))
        deadline = time.monotonic() + 5.0
        while not link.connected and time.monotonic() < deadline:
            link.drain()
        threading.Thread(target=flight_computer, daemon=True).start()
        flooder = Flooder(link.ep.port, 0, 20_000_000, 30.0, tmp_path)  # as fast as it can, up to 30 s
        while link.ep.others_in < 1000:  # the flood is on before the step starts
            link.ep.drain(lambda n: None)
        node.cycle(0)  # publishes sample 0
        t0 = time.monotonic()
        opts = SimpleNamespace(resend_ms=5.0, spin_wait_us=0.0, lockstep_timeout_s=10.0)
        assert _await_command(node, link, threading.Event(), opts, 0)
        waited_s = time.monotonic() - t0
        flood_on = flooder.proc.poll() is None
        flooder.kill()
        print(f"command after {waited_s * 1e3:.1f} ms, {link.resends} resends, {answered[0]} answers; flood on: {flood_on}; "
              f"plant socket {link.ep.summary()}")
        assert node.held_step == 0 and link.resends >= 1
        # asked again during the flood, not after it: the resend period is 5 ms, the bound 1000 periods (a
        # plant that resends only after 5 ms of silence waits for the flood's end, 30 s)
        assert flood_on and waited_s < 5.0
    finally:
        stop.set()
        if flooder is not None:
            flooder.kill()
        fcs.close()
        link.close()
