"""Measure the one-way latency the fault proxy adds: ``python -m sim_bridge.tools.faults.latency_probe``.

Sends numbered probes at a fixed rate fcs->plant, first directly to the sink, then through a
transparent proxy process, and prints median / p99 one-way latency (us) of both and the
difference. Loopback only; bounded by --count / --rate-hz.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

from sim_bridge.tools.faults.process_launcher import FaultProxyProcess
from sim_bridge.tools.faults.traffic_probe import ProbeEndpoint


def _paced_latencies_us(sender: ProbeEndpoint, sink: ProbeEndpoint, dest: tuple[str, int], count: int,
                        rate_hz: float, size_bytes: int) -> np.ndarray:
    """Send ``count`` probes at ``rate_hz``; return one-way latencies (us) of those that arrived."""
    period_ns = round(1e9 / rate_hz)
    sink.records.clear()
    start_ns = time.monotonic_ns() + 10_000_000
    for seq in range(count):
        wait_ns = start_ns + seq * period_ns - time.monotonic_ns()
        if wait_ns > 0:
            time.sleep(wait_ns / 1e9)
        sender.send_probe(dest, seq, size_bytes)
        sink.collect(0.05, until_count=seq + 1)
    sink.collect(0.05)
    latencies = [r.t_recv_ns - r.decoded[1] for r in sink.records if r.decoded is not None]
    return np.asarray(latencies, dtype=np.float64) / 1e3


def _summary(name: str, latencies_us: np.ndarray, count: int) -> str:
    med, p99, worst = np.percentile(latencies_us, [50, 99, 100])
    return f"{name:>12}: n={latencies_us.size}/{count}  median={med:8.1f} us  p99={p99:8.1f} us  max={worst:8.1f} us"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim_bridge.tools.faults.latency_probe", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=5000, help="probes per pass (default: 5000)")
    parser.add_argument("--rate-hz", type=float, default=1000.0, help="send rate, Hz (default: 1000)")
    parser.add_argument("--size-bytes", type=int, default=64, help="datagram size, bytes (default: 64)")
    parser.add_argument("--spec", default="", help="fault spec for the proxied pass (default: transparent)")
    args = parser.parse_args(argv)
    with ProbeEndpoint() as sender, ProbeEndpoint() as sink, tempfile.TemporaryDirectory() as work_dir:
        direct = _paced_latencies_us(sender, sink, sink.addr, args.count, args.rate_hz, args.size_bytes)
        with FaultProxyProcess(args.spec, sink.port, work_dir=work_dir) as proxy:
            proxied = _paced_latencies_us(sender, sink, ("127.0.0.1", proxy.listen_port), args.count,
                                          args.rate_hz, args.size_bytes)
        print(_summary("direct", direct, args.count))
        print(_summary("via proxy", proxied, args.count))
        d_med = np.median(proxied) - np.median(direct)
        d_p99 = np.percentile(proxied, 99) - np.percentile(direct, 99)
        print(f"{'added':>12}: median={d_med:8.1f} us  p99={d_p99:8.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
