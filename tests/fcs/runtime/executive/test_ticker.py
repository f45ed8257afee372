"""Ticker on the fake clock: absolute deadlines, late wakes, slips with skipped ticks, epoch."""
import pytest

from fcs.runtime.executive.clock import FakeClock
from fcs.runtime.executive.ticker import Ticker

P = 1_000_000  # 1 kHz


def test_on_time_ticks_follow_the_grid_without_drift():
    c = FakeClock(5_000)
    t = Ticker(P, c)
    ticks = []
    for _ in range(5):
        ticks.append(t.wait_next())
        assert c.now_ns() == t.deadline_ns
        c.advance(300_000)  # some work each cycle
    assert ticks == [0, 1, 2, 3, 4]
    assert t.deadline_ns == 5_000 + 4 * P    # absolute: epoch + k * period
    assert t.slips == 0 and t.ticks_skipped == 0


def test_late_wake_under_one_period_runs_late_and_does_not_slip():
    c = FakeClock()
    t = Ticker(P, c)
    t.wait_next()
    c.delay_next_wake(700_000)
    assert t.wait_next() == 1
    assert c.now_ns() - t.deadline_ns == 700_000
    assert t.wait_next() == 2 and c.now_ns() == 2 * P   # back on the grid, no drift
    assert t.slips == 0


def test_stall_of_3_5_periods_skips_3_ticks_as_one_slip():
    c = FakeClock()
    t = Ticker(P, c)
    assert t.wait_next() == 0
    c.advance(3 * P + P // 2)      # cycle 0 stalls for 3.5 periods
    assert t.wait_next() == 4      # ticks 1, 2, 3 have passed: skipped, wait for 4
    assert c.now_ns() == 4 * P
    assert (t.slips, t.ticks_skipped, t.ticks) == (1, 3, 2)


def test_stall_of_exactly_two_periods_runs_the_due_tick_on_time():
    c = FakeClock()
    t = Ticker(P, c)
    t.wait_next()
    c.advance(3 * P)
    assert t.wait_next() == 3 and c.now_ns() == 3 * P
    assert (t.slips, t.ticks_skipped) == (1, 2)


def test_wake_a_full_period_late_counts_one_slip_in_that_call():
    c = FakeClock()
    t = Ticker(P, c)
    t.wait_next()
    c.advance(P // 2)
    c.delay_next_wake(P + P // 4)  # asked for tick 1 at 1.0 ms, woke at 2.25 ms
    assert t.wait_next() == 3      # ticks 1 and 2 passed during the late wake
    assert c.now_ns() == 3 * P
    assert (t.slips, t.ticks_skipped) == (1, 2)


def test_epoch_alignment_and_restart():
    c = FakeClock(10 * P + 123)
    t = Ticker(P, c)
    t.set_epoch(2 * P + 400, tick_at_epoch=100)   # plant step 100 was stamped at 2.0004 ms
    # now is 10.000123 ms: first tick not yet past is step 100 + 8 at 10.0004 ms
    assert t.wait_next() == 108
    assert t.deadline_ns == 10 * P + 400 == c.now_ns()
    assert t.slips == 0                            # no slip counted for a (re)start
    assert t.deadline_of(110) == 12 * P + 400
    c.advance(5 * P)
    t.set_epoch(c.now_ns() + 250, tick_at_epoch=0)  # re-phase between ticks
    assert t.wait_next() == 0 and c.now_ns() == 15 * P + 650
    assert t.slips == 0


def test_bad_arguments():
    with pytest.raises(ValueError):
        Ticker(0, FakeClock())
    with pytest.raises(ValueError):
        Ticker.for_rate(3, FakeClock())
    with pytest.raises(RuntimeError):
        Ticker(P, FakeClock()).deadline_of(3)
