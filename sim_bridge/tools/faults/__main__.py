"""Run the UDP fault proxy as its own process: ``python -m sim_bridge.tools.faults --help``.

Writes the ready file (JSON with the bound ports) once both sockets are bound, the stats file
(JSON, atomic temp-file + rename) every --stats-interval-s and on SIGINT/SIGTERM or when
--duration-s elapses, then exits 0. Exit 2: bad command line or fault spec. Exit 1: could not
bind a socket or write a status file at start-up.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import signal
import sys
import threading
import time

from sim_bridge.tools.faults.direction_pipeline import COUNTER_NAMES
from sim_bridge.tools.faults.proxy import LOOPBACK, FaultProxy
from sim_bridge.tools.faults import spec as spec_module
from sim_bridge.tools.faults.spec import FaultSpecError, parse_fault_spec
from sim_bridge.tools.faults.status_files import write_json_atomic

_EPILOG = (
    "FAULT SPEC\n" + (spec_module.__doc__ or "").partition("\n\n")[2]
    + "\nSTATS FILE\n  JSON with link metadata and per-direction counters under \"up\" (fcs->plant)"
    " and \"down\" (plant->fcs):\n  " + ", ".join(COUNTER_NAMES) + ", queued, pending_copies.\n"
    "  \"final\" is true in the file written at exit.\n"
    "\nREADY FILE\n  JSON: pid, host, listen_port, plant_side_port, plant_port, spec, origin_ns.\n"
)


def _origin_arg(text: str) -> str | int:
    if text in ("first", "start"):
        return text
    try:
        return int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be 'first', 'start' or an integer monotonic ns, got {text!r}") from None


def _port_arg(text: str) -> int:
    try:
        port = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer port: {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in [0, 65535], got {port}")
    return port


def _nonneg_float_arg(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value >= 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def _host_arg(text: str) -> str:
    try:
        return str(ipaddress.IPv4Address(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an IPv4 address: {text!r}") from None


def _int_arg(lo: int, hi: int | None = None):
    """An argparse type: an integer in [lo, hi] (no upper bound if hi is None)."""
    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < lo or hi is not None and value > hi:
            raise argparse.ArgumentTypeError(f"must be >= {lo}, got {value}" if hi is None
                                             else f"must be in [{lo}, {hi}], got {value}")
        return value
    return parse


_positive_int_arg = _int_arg(1)


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of the fault-proxy process (every option documented in --help)."""
    parser = argparse.ArgumentParser(
        prog="python -m sim_bridge.tools.faults",
        description="Seeded UDP fault-injection proxy between the flight computer (fcs) and the plant, "
        f"beside the plant (on {LOOPBACK}). The fcs sends to --listen-host:--listen-port; the proxy forwards to "
        "--plant-port from "
        "--plant-side-port and relays the plant's replies back to the fcs address learned from its first datagram.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--spec", default="", help="fault spec (grammar below); empty = transparent proxy (default: '')")
    parser.add_argument("--listen-port", type=_port_arg, default=0,
                        help="UDP port the fcs sends to; 0 = pick a free port (see the ready file) (default: 0)")
    parser.add_argument("--listen-host", type=_host_arg, default=LOOPBACK,
                        help=f"IPv4 address of the listen socket (default {LOOPBACK}; another address of this machine "
                        "by explicit choice, for a flight computer on another machine)")
    parser.add_argument("--plant-port", type=_port_arg, required=True, help="UDP port the plant listens on (required)")
    parser.add_argument("--plant-side-port", type=_port_arg, default=0,
                        help="source port the proxy uses towards the plant; 0 = pick a free port (default: 0)")
    parser.add_argument("--fcs-port", type=_port_arg, default=None,
                        help="fixed UDP port of the fcs on 127.0.0.1, so plant->fcs traffic flows before the fcs "
                        "has sent anything; 0 or omitted: learn it from the fcs's first datagram")
    parser.add_argument("--stats-out", default=None, metavar="PATH",
                        help="write stats JSON here periodically and at exit (atomic rename) (default: none)")
    parser.add_argument("--stats-interval-s", type=_nonneg_float_arg, default=1.0,
                        help="seconds between periodic stats writes; 0 = only at start and exit (default: 1.0)")
    parser.add_argument("--ready-file", default=None, metavar="PATH",
                        help="write JSON with the bound ports here once both sockets are bound (default: none)")
    parser.add_argument("--origin", type=_origin_arg, default="first",
                        help="time origin of outage windows: 'first' = arrival of the first datagram, 'start' = "
                        "proxy start-up, or an integer time.monotonic_ns() value (default: first)")
    parser.add_argument("--duration-s", type=_nonneg_float_arg, default=None,
                        help="exit (writing final stats) after this many seconds; default: run until SIGINT/SIGTERM")
    parser.add_argument("--queue-capacity", type=_positive_int_arg, default=2048,
                        help="datagrams the delay queue holds per direction; more are dropped and counted "
                        "(dropped_queue_full) (default: 2048)")
    parser.add_argument("--max-datagram-bytes", type=_positive_int_arg, default=2048,
                        help="longer datagrams are rejected and counted (rejected_oversize) (default: 2048)")
    parser.add_argument("--socket-buffer-bytes", type=_positive_int_arg, default=1 << 20,
                        help="SO_RCVBUF/SO_SNDBUF requested for both sockets (kernel caps it) (default: 1048576)")
    parser.add_argument("--rt-priority", type=_int_arg(0, 99), default=0,
                        help="SCHED_FIFO priority of the proxy's loop, as the loops it sits between (it stands for "
                             "the network, which another process's CPU does not delay); 0 = none (default: 0)")
    return parser


def _stats_payload(proxy: FaultProxy, final: bool) -> dict:
    payload = proxy.stats()
    payload["final"] = final
    payload["pid"] = os.getpid()
    return payload


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        spec = parse_fault_spec(args.spec)
    except FaultSpecError as error:
        parser.error(str(error))
    origin_ns = time.monotonic_ns() if args.origin == "start" else (None if args.origin == "first" else args.origin)
    try:
        proxy = FaultProxy(
            spec, args.listen_port, (LOOPBACK, args.plant_port), plant_side_port=args.plant_side_port,
            fcs_port=args.fcs_port or None, origin_ns=origin_ns, queue_capacity=args.queue_capacity,
            max_datagram_bytes=args.max_datagram_bytes, socket_buffer_bytes=args.socket_buffer_bytes,
            listen_host=args.listen_host,
        )
    except (OSError, ValueError) as error:
        print(f"fault proxy: cannot open sockets: {error}", file=sys.stderr)
        return 1
    if args.rt_priority:
        from fcs.runtime.executive.realtime import raise_priority
        print(f"fault proxy: real-time priority: {raise_priority(args.rt_priority).detail}", file=sys.stderr)
    with proxy:
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, lambda _signum, _frame: proxy.stop())
        try:
            if args.stats_out:
                write_json_atomic(args.stats_out, _stats_payload(proxy, final=False))
            if args.ready_file:
                write_json_atomic(args.ready_file, {
                    "pid": os.getpid(), "host": args.listen_host, "listen_port": proxy.listen_port,
                    "plant_side_port": proxy.plant_side_port, "plant_port": args.plant_port,
                    "spec": args.spec, "origin_ns": origin_ns,
                })
        except OSError as error:
            print(f"fault proxy: cannot write status file: {error}", file=sys.stderr)
            return 1
        _serve(proxy, args)
        if args.stats_out:
            try:
                write_json_atomic(args.stats_out, _stats_payload(proxy, final=True))
            except OSError as error:
                print(f"fault proxy: cannot write final stats: {error}", file=sys.stderr)
                return 1
    return 0


class _StatsWriter(threading.Thread):
    """Writes the newest stats payload it is given, off the forwarding loop: a file write can block for
    tens of ms when the disk is busy, and the proxy stands for the network, which does not stop for it."""

    def __init__(self, path: str) -> None:
        super().__init__(name="fault-proxy-stats", daemon=True)
        self.path = path
        self._cv = threading.Condition()
        self._payload: dict | None = None
        self._closing = False
        self.error: OSError | None = None

    def put(self, payload: dict) -> None:
        with self._cv:
            self._payload = payload
            self._cv.notify()

    def run(self) -> None:
        while True:
            with self._cv:
                while self._payload is None and not self._closing:
                    self._cv.wait()
                payload, self._payload = self._payload, None
                if payload is None:
                    return
            try:
                write_json_atomic(self.path, payload)
            except OSError as error:
                if self.error is None:
                    self.error = error
                    print(f"fault proxy: cannot write stats: {error}", file=sys.stderr)

    def close(self) -> None:
        """Write what is pending, then stop."""
        with self._cv:
            self._closing = True
            self._cv.notify()
        self.join(timeout=10.0)


def _serve(proxy: FaultProxy, args: argparse.Namespace) -> None:
    """Forward until stopped by a signal or --duration-s; periodic stats go to a writer thread."""
    interval_ns = round(args.stats_interval_s * 1e9) if args.stats_out and args.stats_interval_s > 0 else 0
    start_ns = time.monotonic_ns()
    end_ns = start_ns + round(args.duration_s * 1e9) if args.duration_s is not None else None
    next_stats_ns = start_ns + interval_ns if interval_ns else None
    writer = _StatsWriter(args.stats_out) if interval_ns else None
    if writer is not None:
        writer.start()
    try:
        while not proxy.stop_requested:
            now_ns = time.monotonic_ns()
            wake_ns = end_ns
            if next_stats_ns is not None and (wake_ns is None or next_stats_ns < wake_ns):
                wake_ns = next_stats_ns
            proxy.poll_once(None if wake_ns is None else max(wake_ns - now_ns, 0) / 1e9)
            now_ns = time.monotonic_ns()
            if end_ns is not None and now_ns >= end_ns:
                return
            if next_stats_ns is not None and now_ns >= next_stats_ns:
                next_stats_ns = max(next_stats_ns + interval_ns, now_ns + interval_ns // 2)
                writer.put(_stats_payload(proxy, final=False))
    finally:
        if writer is not None:
            writer.close()    # before the final stats, which the caller writes


if __name__ == "__main__":
    sys.exit(main())
