"""The fault proxy as a real process (python -m sim_bridge.tools.faults) with real 127.0.0.1 sockets.

The test plays both the fcs and the plant with ProbeEndpoints. Every network wait is bounded.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from collections import Counter

import pytest

from sim_bridge.tools.faults.__main__ import build_parser
from sim_bridge.tools.faults.process_launcher import FaultProxyProcess
from sim_bridge.tools.faults.traffic_probe import ProbeEndpoint, pump_probes

pytestmark = [pytest.mark.slow, pytest.mark.process]
LOOPBACK = "127.0.0.1"
PROC_TIMEOUT_S = 30


def within_binomial(count: int, n: int, p: float, sigmas: float = 5.0) -> bool:
    mean, sd = n * p, math.sqrt(n * p * (1 - p))
    return mean - sigmas * sd <= count <= mean + sigmas * sd


def assert_conserved(direction: dict) -> None:
    dropped = sum(v for k, v in direction.items() if k.startswith("dropped_")) + direction["rejected_oversize"]
    assert direction["pending_copies"] == 0
    assert direction["received"] + direction["duplicated"] == direction["forwarded"] + direction["send_errors"] + dropped


@pytest.fixture()
def fcs():
    with ProbeEndpoint() as endpoint:
        yield endpoint


@pytest.fixture()
def plant():
    with ProbeEndpoint() as endpoint:
        yield endpoint


def run_traffic(tmp_path, spec: str, fcs: ProbeEndpoint, plant: ProbeEndpoint, count: int, **pump_kwargs) -> dict:
    """Pump ``count`` probes fcs->plant through a fresh proxy process; return its final stats."""
    with FaultProxyProcess(spec, plant.port, work_dir=tmp_path, stats_interval_s=0) as proxy:
        pump_probes(fcs, plant, (LOOPBACK, proxy.listen_port), count, **pump_kwargs)
    return proxy.final_stats


def test_transparent_forwarding_both_ways(tmp_path, fcs, plant):
    with FaultProxyProcess("", plant.port, work_dir=tmp_path) as proxy:
        listen = (LOOPBACK, proxy.listen_port)
        plant_side = (LOOPBACK, proxy.plant_side_port)
        pump_probes(fcs, plant, listen, 300)
        pump_probes(plant, fcs, plant_side, 300)
    assert [r.seq for r in plant.records] == list(range(300))
    assert [r.seq for r in fcs.records] == list(range(300))
    assert {r.source for r in plant.records} == {plant_side}  # plant sees the proxy as its peer
    assert {r.source for r in fcs.records} == {listen}  # fcs sees replies from where it sent
    stats = proxy.final_stats
    assert stats["fcs_addr"] == list(fcs.addr) and stats["plant_addr"] == list(plant.addr)
    for name in ("up", "down"):
        direction = stats[name]
        assert direction["received"] == direction["forwarded"] == 300
        assert all(v == 0 for k, v in direction.items() if k not in ("received", "forwarded"))


def test_loss_rate_within_statistical_bounds(tmp_path, fcs, plant):
    n = 20_000
    up = run_traffic(tmp_path, "loss=0.05,seed=1", fcs, plant, n)["up"]
    assert up["received"] == n
    assert within_binomial(up["dropped_loss"], n, 0.05)
    assert up["forwarded"] == n - up["dropped_loss"] == len(plant.records)
    seqs = [r.seq for r in plant.records]
    assert None not in seqs and seqs == sorted(set(seqs))  # intact, unique, in order
    assert_conserved(up)


def test_duplicates_arrive_back_to_back_and_match_the_count(tmp_path, fcs, plant):
    n = 8000
    up = run_traffic(tmp_path, "dup=0.05,seed=2", fcs, plant, n)["up"]
    seqs = [r.seq for r in plant.records]
    assert len(seqs) == n + up["duplicated"] == up["forwarded"]
    assert within_binomial(up["duplicated"], n, 0.05)
    counts = Counter(seqs)
    assert sorted(counts) == list(range(n)) and max(counts.values()) == 2
    assert sum(1 for c in counts.values() if c == 2) == up["duplicated"]
    first_at: dict[int, int] = {}
    for index, seq in enumerate(seqs):
        if seq in first_at:
            assert first_at[seq] == index - 1  # the copy follows the original immediately
        else:
            first_at[seq] = index
    assert_conserved(up)


def test_corrupted_datagrams_match_the_count(tmp_path, fcs, plant):
    n = 8000
    up = run_traffic(tmp_path, "corrupt=0.05,seed=3", fcs, plant, n, final_quiet_s=0.2)["up"]
    damaged = [r for r in plant.records if r.decoded is None]
    assert len(plant.records) == n == up["forwarded"]
    assert len(damaged) == up["corrupted"] and within_binomial(up["corrupted"], n, 0.05)
    assert sum(1 for r in damaged if len(r.data) < 64) == up["corrupted_truncated"] > 0
    intact = [r.seq for r in plant.records if r.decoded is not None]
    assert len(set(intact)) == len(intact) == n - up["corrupted"]


def test_reorder_swaps_neighbours(tmp_path, fcs, plant):
    n = 3000
    up = run_traffic(tmp_path, "reorder=0.1,seed=4", fcs, plant, n, final_quiet_s=0.2)["up"]
    seqs = [r.seq for r in plant.records]
    assert sorted(seqs) == list(range(n))  # nothing lost or duplicated
    descents = [(a, b) for a, b in zip(seqs, seqs[1:]) if a > b]
    assert len(descents) == up["reordered"] > 0.05 * n
    assert all(a == b + 1 for a, b in descents)  # only neighbours swap
    assert_conserved(up)


def test_delay_and_jitter_really_delay_and_keep_order(tmp_path, fcs, plant):
    with FaultProxyProcess("up.delay_ms=25,up.jitter_ms=10", plant.port, work_dir=tmp_path) as proxy:
        dest = (LOOPBACK, proxy.listen_port)
        for seq in range(200):
            fcs.send_probe(dest, seq)
            time.sleep(0.001)
        plant.collect(1.0, until_count=200)
    seqs = [r.seq for r in plant.records]
    assert seqs == list(range(200))
    latencies_ms = sorted((r.t_recv_ns - r.decoded[1]) / 1e6 for r in plant.records)
    assert latencies_ms[0] >= 25.0  # never early: release = arrival + 25 ms >= send + 25 ms
    assert latencies_ms[len(latencies_ms) // 2] < 25.0 + 10.0 + 200.0  # loose: noisy shared VM
    assert proxy.final_stats["up"]["delayed"] == 200 and proxy.final_stats["down"]["delayed"] == 0


def test_outage_drops_exactly_the_datagrams_inside_the_windows(tmp_path, fcs, plant):
    windows_s = ((0.3, 0.3), (0.9, 0.2))
    guard_ns = 50_000_000  # no sends scheduled this close before a boundary
    spec = ",".join(f"outage={a}:{b}" for a, b in windows_s)
    bounds_ns = [(round(a * 1e9), round((a + b) * 1e9)) for a, b in windows_s]
    edges_ns = [e for pair in bounds_ns for e in pair]
    with FaultProxyProcess(spec, plant.port, work_dir=tmp_path, origin="start") as proxy:
        origin_ns = proxy.ready["origin_ns"]
        dest = (LOOPBACK, proxy.listen_port)
        sent: dict[int, int] = {}  # seq -> t_send relative to origin, ns
        for seq, at_ns in enumerate(range(100_000_000, 1_300_000_000, 2_000_000)):
            if any(0 <= e - at_ns < guard_ns for e in edges_ns):
                continue
            wait_ns = origin_ns + at_ns - time.monotonic_ns()
            if wait_ns > 0:
                time.sleep(wait_ns / 1e9)
            sent[seq] = fcs.send_probe(dest, seq) - origin_ns
        plant.collect(0.3)
    inside = {s for s, t in sent.items() if any(a <= t < b for a, b in bounds_ns)}
    ambiguous = {s for s, t in sent.items() if any(0 <= e - t < guard_ns for e in edges_ns)}  # test thread ran late
    delivered = {r.seq for r in plant.records}
    up = proxy.final_stats["up"]
    assert len(inside - ambiguous) > 150 and len(set(sent) - inside - ambiguous) > 250
    assert delivered.isdisjoint(inside - ambiguous)
    assert set(sent) - inside - ambiguous <= delivered
    assert len(inside - ambiguous) <= up["dropped_outage"] <= len(inside | ambiguous)
    assert up["received"] == len(sent) and up["forwarded"] == len(delivered)


def test_same_seed_gives_the_same_decisions(tmp_path, fcs):
    def received_bytes(spec: str, run: int) -> list[bytes]:
        with ProbeEndpoint() as plant:
            run_traffic(tmp_path / str(run), spec, fcs, plant, 2000, fixed_stamps=True)
            return [r.data for r in plant.records]

    spec = "loss=0.1,dup=0.05,corrupt=0.05,seed={}"
    first, second, other = (received_bytes(spec.format(seed), run) for run, seed in enumerate((42, 42, 43)))
    assert first == second
    assert first != other
    assert len(first) != 2000  # faults really happened


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_signal_writes_final_stats_and_exits_zero(tmp_path, fcs, plant, signum):
    proxy = FaultProxyProcess("loss=0.5", plant.port, work_dir=tmp_path, stats_interval_s=0.05)
    proxy.start()
    try:
        for seq in range(50):
            fcs.send_probe((LOOPBACK, proxy.listen_port), seq)
        stats = None
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:  # periodic stats show the traffic while running
            stats = proxy.read_stats()
            if stats and stats["up"]["received"] == 50:
                break
            time.sleep(0.02)
        assert stats["up"]["received"] == 50 and stats["final"] is False
        final = proxy.stop(signum=signum)
    finally:
        proxy.kill()
    assert proxy.returncode == 0
    assert final["final"] is True and final["up"]["received"] == 50
    assert final["up"]["dropped_loss"] + final["up"]["forwarded"] == 50
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temp files behind


def test_proxy_does_not_spin_while_idle_or_holding_delayed_datagrams(tmp_path, fcs, plant):
    ticks_per_s = os.sysconf("SC_CLK_TCK")

    def cpu_s(pid: int) -> float:
        with open(f"/proc/{pid}/stat") as handle:
            fields = handle.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / ticks_per_s  # utime + stime

    with FaultProxyProcess("delay_ms=500", plant.port, work_dir=tmp_path) as proxy:
        time.sleep(0.1)
        before = cpu_s(proxy.pid)
        time.sleep(0.4)  # idle
        fcs.send_probe((LOOPBACK, proxy.listen_port), 0)
        plant.collect(2.0, until_count=1)  # the proxy holds it ~500 ms
        used = cpu_s(proxy.pid) - before
    assert len(plant.records) == 1
    assert used < 0.15  # a spinning loop would burn ~0.9 s of CPU here


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sim_bridge.tools.faults", *args], capture_output=True, text=True,
                          timeout=PROC_TIMEOUT_S)


def test_bad_spec_exits_2_naming_the_key():
    result = _run_cli("--spec", "loss=0.1,up.dup=2", "--plant-port", "9")
    assert result.returncode == 2
    assert "'up.dup'" in result.stderr and "probability" in result.stderr


def test_port_in_use_exits_1_with_message(plant):
    result = _run_cli("--listen-port", str(plant.port), "--plant-port", "9", "--duration-s", "1")
    assert result.returncode == 1
    assert "cannot open sockets" in result.stderr


def test_help_documents_every_option():
    result = _run_cli("--help")
    assert result.returncode == 0
    actions = [a for a in build_parser()._actions if a.option_strings]
    assert len(actions) >= 12
    for action in actions:
        assert action.help, f"{action.option_strings} has no help"
        assert action.option_strings[-1] in result.stdout
    for key in ("loss=", "dup=", "reorder=", "corrupt=", "delay_ms=", "jitter_ms=", "outage=", "seed=", "up.", "down."):
        assert key in result.stdout


def test_duration_exits_zero_with_final_stats_and_bad_stats_path_exits_1(tmp_path):
    stats_path = tmp_path / "stats.json"
    result = _run_cli("--plant-port", "9", "--duration-s", "0.2", "--stats-out", str(stats_path))
    assert result.returncode == 0, result.stderr
    assert '"final": true' in stats_path.read_text()
    result = _run_cli("--plant-port", "9", "--duration-s", "0.2", "--stats-out", str(tmp_path / "no" / "s.json"))
    assert result.returncode == 1
    assert "cannot write status file" in result.stderr
