"""Clocks: fake clock arithmetic, sleep-then-spin logic, real clock sanity."""
import time

import pytest

from fcs.runtime.executive import sleep as native
from fcs.runtime.executive.clock import FakeClock, MonotonicClock, monotonic_ns
from fcs.runtime.executive.sleep import sleep_then_spin_until_ns


def test_monotonic_ns_is_clock_monotonic():
    assert monotonic_ns is time.monotonic_ns
    assert "CLOCK_MONOTONIC" in time.get_clock_info("monotonic").implementation
    a = MonotonicClock().now_ns()
    b = monotonic_ns()
    assert isinstance(a, int) and b >= a


def test_fake_clock_advance_set_and_wait():
    c = FakeClock(100)
    c.advance(50)
    assert c.now_ns() == 150
    c.set(1000)
    assert c.now_ns() == 1000
    with pytest.raises(ValueError, match="cannot go back"):
        c.set(999)
    with pytest.raises(ValueError):
        c.advance(-1)
    c.wait_until_ns(900)          # already past: no wait, no time change
    assert c.now_ns() == 1000 and c.waits == 0
    c.wait_until_ns(5000)
    assert c.now_ns() == 5000 and c.waits == 1
    c.delay_next_wake(70)
    c.wait_until_ns(6000)
    assert c.now_ns() == 6070     # one-shot late wake
    c.wait_until_ns(7000)
    assert c.now_ns() == 7000


class _ScriptedTime:
    """now() advances by read_cost_ns per read; sleep_until(t) moves the time to t (an absolute sleep)."""

    def __init__(self, read_cost_ns):
        self.t = 0
        self.read_cost_ns = read_cost_ns
        self.sleeps = []
        self.reads = 0

    def now(self):
        self.reads += 1
        self.t += self.read_cost_ns
        return self.t

    def sleep_until(self, t_ns):
        self.sleeps.append(t_ns)
        self.t = max(self.t, t_ns)


def test_sleep_then_spin_sleeps_all_but_margin_then_spins():
    st = _ScriptedTime(read_cost_ns=1000)
    sleep_then_spin_until_ns(1_000_000, 300_000, st.now, st.sleep_until)
    # first read at 1000 ns: sleep to the absolute 1e6 - 3e5 ns, then spin reads of 1 us to the deadline
    assert st.sleeps == [700_000]
    assert st.t >= 1_000_000 and st.t < 1_000_000 + 1000
    assert st.reads > 250  # it really spun the margin


def test_sleep_then_spin_within_margin_does_not_sleep():
    st = _ScriptedTime(read_cost_ns=10_000)
    sleep_then_spin_until_ns(200_000, 300_000, st.now, st.sleep_until)
    assert st.sleeps == [] and st.t >= 200_000


def test_real_wait_reaches_deadline():
    c = MonotonicClock()
    deadline = c.now_ns() + 2_000_000
    c.wait_until_ns(deadline, 300_000)
    assert c.now_ns() >= deadline


def test_absolute_sleep_and_readable_wait_reach_their_deadlines():
    """clock_nanosleep(TIMER_ABSTIME) returns at or after its deadline (never before: the kernel's
    contract); ppoll on a socket with nothing to read returns False at its deadline, True at once when
    a datagram is waiting."""
    import socket
    assert native.available()
    deadline = monotonic_ns() + 2_000_000
    native.sleep_until_ns(deadline)
    assert monotonic_ns() >= deadline
    native.sleep_until_ns(monotonic_ns() - 1_000_000)      # a deadline in the past: returns at once
    a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        a.bind(("127.0.0.1", 0))
        deadline = monotonic_ns() + 3_000_000
        assert native.wait_readable_until_ns(a.fileno(), deadline) is False
        assert monotonic_ns() >= deadline
        b.sendto(b"x", a.getsockname())
        assert native.wait_readable_until_ns(a.fileno(), monotonic_ns() + 5_000_000_000) is True
    finally:
        a.close()
        b.close()
