"""How the sim-bridge process drives its node: lockstep (deterministic) or real time (the wall clock).

Lockstep: cycle k publishes sample k; the plant then waits for the command for step k, resending the
sample (freshly signed) every `resend_ms` until it comes, and gives up with a clear error after
`lockstep_timeout_s`; stale and duplicate commands are refused by step counter at the link, so lost,
duplicated or reordered datagrams cannot desynchronise the pair. Real time: the executive's ticker on
CLOCK_MONOTONIC at the fixed rate whatever the controller does; the node applies the newest command
and the failsafe watches the silence.
"""
from __future__ import annotations

import time

from fcs.icd import reasons as R
from fcs.runtime.executive.clock import MonotonicClock, monotonic_ns
from fcs.runtime.executive.ticker import Ticker


class LinkGaveUp(RuntimeError):
    """The flight computer did not speak, or did not answer within the timeout."""


def wait_for_fcs(link, stop, connect_timeout_s: float, log) -> None:
    """Until the first authentic message from the flight computer (it speaks first)."""
    deadline = time.monotonic() + connect_timeout_s
    while not link.connected:
        if stop.is_set():
            return
        left = deadline - time.monotonic()
        if left <= 0:
            raise LinkGaveUp(f"no authentic message from the flight computer within "
                             f"{connect_timeout_s:.0f} s on port {link.ep.port}")
        n = link.ep.recv_wait(min(0.1, left))
        if n >= 0:
            link.handle(n)
    log(f"flight computer connected from {link.ep.peer[0]}:{link.ep.peer[1]}")


def _await_command(node, link, stop, opts, k: int) -> bool:
    """Lockstep: until the command for step k is held; False if stopped. Resends sample k meanwhile."""
    resend_s = opts.resend_ms / 1000.0
    spin_s = max(0.0, opts.spin_wait_us) / 1e6
    t_sent = time.monotonic()
    while node.held_step != k:
        n = link.ep.recv_wait(resend_s, spin_s)
        if n < 0:
            if stop.is_set():
                return False
            if time.monotonic() - t_sent > opts.lockstep_timeout_s:
                raise LinkGaveUp(f"lockstep: no command for step {k} within {opts.lockstep_timeout_s:.1f} s "
                                 f"({link.resends} resends so far); giving up")
            link.resend(node.sample)
            continue
        if link.handle(n) == R.ACCEPTED:
            if link.cmd.step == k:
                link.record_latency(link.cmd, link.ep.rx_mono_ns)
            else:
                # An authentic command for another step cannot answer sample k (a flight computer
                # bug): forget it, and let the real answer for k still be accepted.
                node.held_step = k - 1
                link.rx.last_step = k - 1
    return True


def run_lockstep(node, link, stop, opts, log) -> None:
    wait_for_fcs(link, stop, opts.connect_timeout_s, log)
    node.connected()
    node.t_start_ns = monotonic_ns()
    for k in range(node.n + 1):
        if stop.is_set():
            break
        node.cycle(k)                    # integrates interval k-1, publishes sample k
        if node.done or not _await_command(node, link, stop, opts, k):
            break
    node.t_end_ns = monotonic_ns()


def run_realtime(node, link, stop, opts, log) -> Ticker:
    """Run on the ticker until the run ends; returns the ticker (its slips go into the summary)."""
    wait_for_fcs(link, stop, opts.connect_timeout_s, log)
    node.connected()
    period_ns = node.exec.period_ns
    ticker = Ticker(period_ns, MonotonicClock(), int(opts.spin_margin_us * 1000))
    t0 = monotonic_ns() + 2 * period_ns
    ticker.set_epoch(t0, 0)
    node.exec.ticker = ticker
    node.t_start_ns = t0
    node.failsafe.arm(t0)
    node.exec.run(stop=lambda: stop.is_set() or node.done)
    node.t_end_ns = monotonic_ns()
    return ticker
