"""Clocks: fake clock arithmetic, lockstep rejection, sleep-then-spin logic, real clock sanity."""
import time

import pytest

from fcs.runtime.executive.clock import (FakeClock, MonotonicClock, monotonic_ns,
                                 sleep_then_spin_until_ns)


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
    """now() advances by read_cost_ns per read; sleep() advances by the slept time."""

    def __init__(self, read_cost_ns):
        self.t = 0
        self.read_cost_ns = read_cost_ns
        self.sleeps = []
        self.reads = 0

    def now(self):
        self.reads += 1
        self.t += self.read_cost_ns
        return self.t

    def sleep(self, s):
        self.sleeps.append(s)
        self.t += int(round(s * 1e9))


def test_sleep_then_spin_sleeps_all_but_margin_then_spins():
    st = _ScriptedTime(read_cost_ns=1000)
    sleep_then_spin_until_ns(1_000_000, 300_000, st.now, st.sleep)
    # first read at 1000 ns: sleep (1e6 - 1000 - 3e5) ns, then spin reads of 1 us to the deadline
    assert st.sleeps == [pytest.approx(699_000e-9)]
    assert st.t >= 1_000_000 and st.t < 1_000_000 + 1000
    assert st.reads > 250  # it really spun the margin


def test_sleep_then_spin_within_margin_does_not_sleep():
    st = _ScriptedTime(read_cost_ns=10_000)
    sleep_then_spin_until_ns(200_000, 300_000, st.now, st.sleep)
    assert st.sleeps == [] and st.t >= 200_000


def test_real_wait_reaches_deadline():
    c = MonotonicClock()
    deadline = c.now_ns() + 2_000_000
    c.wait_until_ns(deadline, 300_000)
    assert c.now_ns() >= deadline
