"""FaultProxy in this process over real 127.0.0.1 sockets, driven by a fake clock where timing matters."""

from __future__ import annotations

import threading

import pytest

from sim_bridge.tools.faults.proxy import FaultProxy
from sim_bridge.tools.faults.spec import parse_fault_spec
from sim_bridge.tools.faults.traffic_probe import ProbeEndpoint, decode_probe

S = 1_000_000_000
WAIT_S = 2.0  # upper bound for one poll to see a loopback datagram (returns as soon as it does)


class FakeClock:
    def __init__(self, now_ns: int = 0) -> None:
        self.now_ns = now_ns

    def __call__(self) -> int:
        return self.now_ns


@pytest.fixture()
def endpoints():
    with ProbeEndpoint() as fcs, ProbeEndpoint() as plant:
        yield fcs, plant


def send_and_poll(proxy: FaultProxy, sender: ProbeEndpoint, dest, seq: int) -> None:
    received_before = proxy.up.stats.received + proxy.down.stats.received
    sender.send_probe(dest, seq, t_send_ns=seq)
    while proxy.up.stats.received + proxy.down.stats.received == received_before:
        proxy.poll_once(WAIT_S)


def delivered_seqs(endpoint: ProbeEndpoint) -> list[int]:
    endpoint.collect(0.05)
    return [r.seq for r in endpoint.records]


def test_outage_boundaries_exact_with_explicit_origin(endpoints):
    fcs, plant = endpoints
    clock = FakeClock()
    spec = parse_fault_spec("outage=1:0.5,up.outage=3:0.25")
    with FaultProxy(spec, 0, plant.addr, origin_ns=10 * S, clock_ns=clock) as proxy:
        dest = ("127.0.0.1", proxy.listen_port)
        times = [10 * S + t for t in (0, S - 1, S, S + S // 2 - 1, S + S // 2, 3 * S - 1, 3 * S, 3 * S + S // 4)]
        for seq, t in enumerate(times):
            clock.now_ns = t
            send_and_poll(proxy, fcs, dest, seq)
        assert delivered_seqs(plant) == [0, 1, 4, 5, 7]
        assert proxy.up.stats.dropped_outage == 3
        # Down direction has only the shared window: at 3.0 s it is open.
        plant_side = ("127.0.0.1", proxy.plant_side_port)
        for seq, t in enumerate((10 * S + S + 1, 10 * S + 3 * S + 1)):
            clock.now_ns = t
            send_and_poll(proxy, plant, plant_side, seq)
        assert delivered_seqs(fcs) == [1]
        assert proxy.down.stats.dropped_outage == 1
        assert proxy.stats()["origin"] == "explicit"


def test_default_origin_is_the_first_datagram(endpoints):
    fcs, plant = endpoints
    clock = FakeClock(now_ns=500 * S)
    with FaultProxy(parse_fault_spec("outage=1:1"), 0, plant.addr, clock_ns=clock) as proxy:
        dest = ("127.0.0.1", proxy.listen_port)
        assert proxy.stats()["since_origin_s"] is None
        for seq, offset in enumerate((0, S - 1, S, 2 * S - 1, 2 * S)):
            clock.now_ns = 777 * S + offset
            send_and_poll(proxy, fcs, dest, seq)
        assert delivered_seqs(plant) == [0, 1, 4]
        assert proxy.stats()["since_origin_s"] == 2.0


def test_learns_fcs_address_and_ignores_other_senders(endpoints):
    fcs, plant = endpoints
    with FaultProxy(parse_fault_spec(""), 0, plant.addr) as proxy, ProbeEndpoint() as intruder:
        dest = ("127.0.0.1", proxy.listen_port)
        plant_side = ("127.0.0.1", proxy.plant_side_port)
        # Plant talks before the fcs is known: nowhere to send it.
        send_and_poll(proxy, plant, plant_side, 100)
        assert proxy.down.stats.dropped_no_peer == 1
        send_and_poll(proxy, fcs, dest, 1)
        assert proxy.fcs_addr == fcs.addr
        assert delivered_seqs(plant) == [1]
        assert plant.records[0].source == plant_side
        # The listen socket is now connected to the fcs: the kernel discards the intruder.
        intruder.send_probe(dest, 666)
        intruder.send_probe(plant_side, 667)
        proxy.poll_once(0.1)
        send_and_poll(proxy, plant, plant_side, 2)
        assert delivered_seqs(fcs) == [2]
        assert fcs.records[0].source == dest
        assert delivered_seqs(plant) == [1]
        assert proxy.up.stats.received == 1 and proxy.down.stats.received == 2


def test_fixed_fcs_port_lets_the_plant_talk_first(endpoints):
    fcs, plant = endpoints
    with FaultProxy(parse_fault_spec(""), 0, plant.addr, fcs_port=fcs.port) as proxy:
        send_and_poll(proxy, plant, ("127.0.0.1", proxy.plant_side_port), 5)
        assert delivered_seqs(fcs) == [5]
        assert proxy.down.stats.dropped_no_peer == 0 and proxy.fcs_addr == fcs.addr


def test_oversize_rejected_and_unreachable_plant_counted(endpoints):
    fcs, _ = endpoints
    with ProbeEndpoint() as gone:
        dead_port = gone.port
    with FaultProxy(parse_fault_spec(""), 0, ("127.0.0.1", dead_port), max_datagram_bytes=100) as proxy:
        dest = ("127.0.0.1", proxy.listen_port)
        fcs.send_raw(dest, bytes(101))
        while proxy.up.stats.received == 0:
            proxy.poll_once(WAIT_S)
        assert proxy.up.stats.rejected_oversize == 1 and proxy.up.stats.forwarded == 0
        send_and_poll(proxy, fcs, dest, 1)  # forwarded to a closed port: ICMP port unreachable
        for _ in range(20):
            if proxy.up.stats.peer_unreachable:
                break
            proxy.poll_once(0.05)
        assert proxy.up.stats.peer_unreachable >= 1


def test_corruption_reaches_the_plant_and_is_detectable(endpoints):
    fcs, plant = endpoints
    with FaultProxy(parse_fault_spec("corrupt=1,seed=4"), 0, plant.addr) as proxy:
        dest = ("127.0.0.1", proxy.listen_port)
        for seq in range(50):
            send_and_poll(proxy, fcs, dest, seq)
        plant.collect(0.05)
        assert len(plant.records) == 50
        assert all(decode_probe(r.data) is None for r in plant.records)
        assert proxy.up.stats.corrupted == 50


def test_serve_until_stopped_returns_after_stop_from_another_thread(endpoints):
    _, plant = endpoints
    with FaultProxy(parse_fault_spec(""), 0, plant.addr) as proxy:
        worker = threading.Thread(target=proxy.serve_until_stopped)
        worker.start()
        proxy.stop()
        worker.join(timeout=5.0)
        assert not worker.is_alive()
        assert proxy.stop_requested


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        (dict(plant_addr=("10.0.0.1", 5000)), "loopback"),
        (dict(plant_addr=("127.0.0.1", 0)), "plant port"),
        (dict(plant_addr=("127.0.0.1", 70000)), "plant port"),
        (dict(listen_port=-1), "listen_port"),
        (dict(plant_side_port=65536), "plant_side_port"),
        (dict(origin_ns=1.5), "origin_ns"),
        (dict(fcs_port=0), "fcs_port"),
    ],
)
def test_bad_arguments_are_refused(kwargs, fragment):
    args = dict(spec=parse_fault_spec(""), listen_port=0, plant_addr=("127.0.0.1", 5000))
    args.update(kwargs)
    with pytest.raises(ValueError, match=fragment):
        FaultProxy(**args)


def test_spec_must_be_a_fault_spec():
    with pytest.raises(TypeError):
        FaultProxy("loss=0.1", 0, ("127.0.0.1", 5000))  # type: ignore[arg-type]
