"""How the fcs process drives its node: lockstep (one cycle per received sample) or real time (a ticker).

Lockstep (PX4-style: the flight computer's clock is the sample time): speak first, then one executive
cycle per new sample, tick = the sample's step; a resent sample is answered by the link; after the
last step, linger to answer resends until the plant says the run is over. Real time: the executive runs on
the sample pacer (fcs.app.pacer): each cycle starts when its sample arrives, or at its deadline on this
process's own grid.
"""
from __future__ import annotations

import time

from fcs.app.pacer import SamplePacer
from fcs.runtime.executive.clock import monotonic_ns


class PlantSilent(RuntimeError):
    """No sensor sample from the plant for longer than the idle timeout."""


def hello_until_first_sample(link, stop, idle_timeout_s: float, plant_port: int) -> None:
    """Speak first (the plant learns our address from an authentic HEARTBEAT), then wait for a sample."""
    deadline = time.monotonic() + idle_timeout_s
    next_hello = 0.0
    while not link.have_new and not stop.is_set():
        now = time.monotonic()
        if now > deadline:
            host, port = link.ep.peer
            raise PlantSilent(f"no sensor sample from {host}:{port} within {idle_timeout_s:.0f} s")
        if now >= next_hello:
            link.hello()
            next_hello = now + 0.2
        n = link.ep.recv_wait(0.05)
        if n >= 0:
            link.handle(n)
    link.send_parameters()  # the plant knows our address now: our gains for its ground-station port


def run_lockstep(node, link, stop, opts) -> None:
    hello_until_first_sample(link, stop, opts.idle_timeout_s, opts.plant_port)
    last_rx = time.monotonic()
    n_steps = node.m.n_steps
    while not stop.is_set() and not link.end_seen:
        if link.have_new:
            node.cycle(link.sample.step)
            if node.last_step_done >= n_steps - 1:
                _linger(link, stop)
                return
        n = link.ep.recv_wait(0.1, opts.spin_wait_us / 1e6)
        if n < 0:
            if time.monotonic() - last_rx > opts.idle_timeout_s:
                raise PlantSilent(f"lockstep: no datagram from the plant for {opts.idle_timeout_s:.0f} s")
            continue
        last_rx = time.monotonic()
        link.handle(n)


def _linger(link, stop, seconds: float = 1.0) -> None:
    """After the last step: keep answering resends until the plant says the run is over."""
    t_end = time.monotonic() + seconds
    while not link.end_seen and not stop.is_set() and time.monotonic() < t_end:
        n = link.ep.recv_wait(0.05)
        if n >= 0:
            link.handle(n)


def run_realtime(node, link, stop, opts, pacer: SamplePacer) -> None:
    """Run on the sample pacer until the run ends."""
    hello_until_first_sample(link, stop, opts.idle_timeout_s, opts.plant_port)
    node.exec.ticker = pacer
    pacer.start()
    n_steps = node.m.n_steps
    idle_ns = opts.idle_timeout_s * 1e9

    def done() -> bool:
        if stop.is_set() or link.end_seen or node.last_step_done >= n_steps - 1:
            return True
        if monotonic_ns() - link.last_rx_ns > idle_ns:
            raise PlantSilent(f"real time: no sensor sample for {opts.idle_timeout_s:.0f} s")
        return False

    node.exec.run(stop=done)
