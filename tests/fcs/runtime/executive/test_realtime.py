"""Real ticker smoke test (<= 1 s wall, robust assertions only), floor, real-time helpers."""
import gc
import os
import threading

import pytest

from sim_bridge.tools.bench.executive import make_dummy_task
from sim_bridge.tools.cli.timing_cmd import slips_near_stalls
from fcs.runtime.executive.clock import FakeClock, MonotonicClock
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.floor import measure_spin_floor
from fcs.runtime.executive.perf import C_FIRST_START_NS, C_FIRST_TICK, C_LAST_START_NS, C_LAST_TICK
from fcs.runtime.executive.realtime import (LoopGc, collect_since_freeze, pin_cpu, raise_priority,
                                    restore_priority, unpin_cpu)
from fcs.runtime.executive.schedule import TaskSpec
from fcs.runtime.executive.ticker import Ticker


@pytest.mark.realtime
def test_real_ticker_smoke_every_cycle_accounted():
    clock = MonotonicClock()
    ticker = Ticker.for_rate(1000, clock)
    tasks = [TaskSpec("work", 1000, 0, 500), TaskSpec("slow", 100, 3, 300)]
    ex = Executive(1000, tasks, {"work": make_dummy_task(20), "slow": make_dummy_task(5)},
                   clock, ticker)
    t0 = clock.now_ns()
    ran = ex.run(n_cycles=400)
    wall_s = (clock.now_ns() - t0) / 1e9
    p = ex.perf
    assert ran == p.cycles_run == 400
    assert p.ticks_elapsed == p.cycles_run + p.ticks_skipped
    assert p.slips == ticker.slips and p.ticks_skipped == ticker.ticks_skipped
    assert p.period_error.count == 400
    assert p.period_error.min_ns >= 0             # spinning never starts a tick early
    first, last = p.counter(C_FIRST_TICK), p.counter(C_LAST_TICK)
    due_slow = sum(1 for t in range(first, last + 1) if t % 10 == 3)   # 100 Hz, offset 3
    assert due_slow - p.ticks_skipped <= int(p.task_runs[1]) <= due_slow
    assert int(p.task_runs[0]) == 400
    span_ns = p.counter(C_LAST_START_NS) - p.counter(C_FIRST_START_NS)
    rate_hz = (p.ticks_elapsed - 1) / (span_ns / 1e9)
    assert 900 < rate_hz < 1010                    # loose: the grid is absolute
    assert wall_s < 1.0
    print(f"\nsmoke: {ran} cycles in {wall_s:.3f} s, grid rate {rate_hz:.1f} Hz, "
          f"period error {p.period_error.summary_us()}, slips {p.slips}, "
          f"skipped {p.ticks_skipped}, overruns {p.task_overruns_total}")


@pytest.mark.realtime
def test_real_floor_short_run():
    f = measure_spin_floor(1000, 0.2)
    assert f["ticks"] >= 200 and f["ticks"] == f["ticks_run"] + f["ticks_skipped"]
    assert f["period_error_us"]["min"] >= 0
    print(f"\nfloor: {f['period_error_us']}")


def test_floor_on_fake_clock_is_exact():
    f = measure_spin_floor(500, 0.1, clock=FakeClock(7))
    assert (f["ticks"], f["slips"], f["ticks_skipped"]) == (50, 0, 0)
    assert f["period_error_us"]["count"] == 50 and f["period_error_us"]["max"] == 0.0
    with pytest.raises(ValueError):
        measure_spin_floor(0, 1.0)


class _StallingClock(FakeClock):
    """A FakeClock whose wake-ups of the given waits (1 = the first) come late by the given ns."""

    def __init__(self, stalls: dict) -> None:
        super().__init__(0)
        self.stalls, self.n = dict(stalls), 0

    def wait_until_ns(self, deadline_ns: int, spin_margin_ns: int = 0) -> None:
        self.n += 1
        if self.n in self.stalls:
            self.delay_next_wake(self.stalls[self.n])
        super().wait_until_ns(deadline_ns, spin_margin_ns)


def test_the_floor_keeps_the_time_of_each_miss():
    """1 kHz for 1 s: a wake-up 0.9 ms late is no miss; 1.0 ms and 2.5 ms late are, and slips. A miss's time
    is when the loop ran again: wait 300 (tick 300) woke at 301 ms and ran tick 301 at once; wait 600 (tick
    601, after the first slip) woke at 603.5 ms and ran tick 604 at its deadline."""
    f = measure_spin_floor(1000, 1.0, clock=_StallingClock({100: 900_000, 300: 1_000_000, 600: 2_500_000}))
    assert (f["misses_over_1ms"], f["slips"], f["ticks_skipped"]) == (2, 2, 1 + 3)
    assert f["miss_mono_ns"] == [301_000_000, 604_000_000]
    assert f["period_error_us"]["max"] == 900.0


def _in_thread(fn):
    out = {}

    def body():
        try:
            out["value"] = fn()
        except BaseException as exc:  # surface in the test thread
            out["error"] = exc
    th = threading.Thread(target=body)
    th.start()
    th.join(5.0)
    if "error" in out:
        raise out["error"]
    return out["value"]


def test_pin_cpu_reports_and_restores():
    def body():
        allowed = os.sched_getaffinity(0)
        cpu = min(allowed)
        r = pin_cpu(cpu)
        got = os.sched_getaffinity(0)
        bad = pin_cpu(10_000)
        back = unpin_cpu(allowed)
        return r, got, bad, back, os.sched_getaffinity(0) == allowed, cpu
    r, got, bad, back, restored, cpu = _in_thread(body)
    assert r.ok and got == {cpu} and f"cpu {cpu}" in r.detail
    assert not bad.ok and "not in allowed set" in bad.detail
    assert back.ok and restored


def test_raise_priority_says_what_took_effect_and_restores():
    def body():
        before = (os.sched_getscheduler(0), os.getpriority(os.PRIO_PROCESS, 0))
        r = raise_priority(fifo_priority=10, nice=-5)
        during = os.sched_getscheduler(0)
        nice_during = os.getpriority(os.PRIO_PROCESS, 0)
        back = restore_priority(r)
        after = (os.sched_getscheduler(0), os.getpriority(os.PRIO_PROCESS, 0))
        return r, during, nice_during, back, before, after
    r, during, nice_during, back, before, after = _in_thread(body)
    assert r.detail
    if r.policy == "fifo":
        assert r.ok and during == os.SCHED_FIFO
    elif r.policy == "nice":
        assert r.ok and nice_during < r.prev_nice and "SCHED_FIFO refused" in r.detail
    else:
        assert not r.ok
    assert back.ok and after == before
    print(f"\nraise_priority: ok={r.ok} policy={r.policy}: {r.detail}")


def test_loop_gc_freezes_disables_and_restores():
    assert gc.isenabled()
    with LoopGc() as g:
        assert not gc.isenabled()
        assert g.frozen > 0 and gc.get_freeze_count() > 0
        collect_since_freeze(0, 0)     # works while disabled
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_slips_are_split_by_a_stall_of_the_machine_near_them():
    first = 5_000_000_000
    sps = [0] * 10
    sps[2], sps[5], sps[9] = 3, 1, 2                 # seconds of the loop
    misses = [first + 1_500_000_000, first + 9_999_000_000, first - 10]   # seconds 1 and 9, one before the loop
    near = slips_near_stalls(sps, first, misses)
    assert near == {"with_a_stall": 3 + 2, "without": 1, "seconds_with_slips": 3, "seconds_with_misses": 2}
