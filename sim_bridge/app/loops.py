"""How the sim-bridge process drives its node: lockstep (deterministic) or real time (the wall clock).

Lockstep: cycle k publishes sample k; the plant then waits for the command for step k, resending the
sample (freshly signed) every `resend_ms` since it was sent until the command comes - on the step's
own deadline, whatever else arrives meanwhile (a flood of other datagrams cannot keep a lost command
from being asked for again) - and gives up with a clear error after `lockstep_timeout_s`; stale and
duplicate commands are refused by step counter at the link, so lost, duplicated or reordered
datagrams cannot desynchronise the pair. Real time: the executive's ticker on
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
    """Lockstep: until the command for step k is held; False if stopped. Resends sample k every
    resend_ms since it was sent (the step's deadlines), however many other datagrams arrive."""
    resend_s = opts.resend_ms / 1000.0
    spin_s = max(0.0, opts.spin_wait_us) / 1e6
    t_sent = time.monotonic()
    next_resend = t_sent + resend_s
    while node.held_step != k:
        now = time.monotonic()
        n = link.ep.recv_wait(max(0.0, next_resend - now), max(0.0, t_sent + spin_s - now))  # spin, then block
        if n >= 0:
            _take(node, link, n, k)
        if node.held_step == k or time.monotonic() < next_resend:
            continue
        # The deadline has passed (checked after every datagram, so a flood cannot hold it off): read
        # what is pending first, within the budget (a plant that woke late finds its command there),
        # then ask again if the command is still missing.
        link.ep.drain(lambda m: _take(node, link, m, k))
        if node.held_step == k:
            continue
        now = time.monotonic()
        if stop.is_set():
            return False
        if now - t_sent > opts.lockstep_timeout_s:
            raise LinkGaveUp(f"lockstep: no command for step {k} within {opts.lockstep_timeout_s:.1f} s "
                             f"({link.resends} resends so far); giving up")
        link.resend(node.sample)
        next_resend += resend_s * (int((now - next_resend) / resend_s) + 1)  # the next deadline ahead
    return True


def _take(node, link, n: int, k: int) -> None:
    """Handle one datagram while waiting for the command for step k."""
    if link.handle(n) == R.ACCEPTED:
        if link.cmd.step == k:
            link.note_latency(link.cmd, link.ep.rx_mono_ns)   # into the histogram after the next sample
        else:
            # An authentic command for another step cannot answer sample k (a flight computer
            # bug): forget it, and let the real answer for k still be accepted.
            node.held_step = k - 1
            link.rx.last_step = k - 1


def run_lockstep(node, link, stop, opts, log) -> None:
    wait_for_fcs(link, stop, opts.connect_timeout_s, log)
    node.connected()
    node.t_start_ns = monotonic_ns()
    for k in range(node.n + 1):
        if stop.is_set():
            break
        node.cycle(k)                    # integrates interval k-1, publishes sample k
        link.flush_latency()             # the command k-1's latency, now that sample k is out
        if node.done or not _await_command(node, link, stop, opts, k):
            break
    link.flush_latency()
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
