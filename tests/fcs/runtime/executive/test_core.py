"""Executive on the fake clock: exact overrun/slip/skip accounting, lockstep, faults, events."""
import threading

import numpy as np
import pytest

from fcs.runtime.executive.clock import FakeClock
from fcs.runtime.executive.events import (EV_CYCLE_OVERRUN, EV_SLIP, EV_TASK_FAULT, EV_TASK_OVERRUN,
                                  EV_TICK_REJECTED)
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.schedule import ScheduleError, TaskSpec
from fcs.runtime.executive.ticker import Ticker

P = 1_000_000


class Recorder:
    """A task that records (tick, now_ns) and costs `cost_ns` of fake time (or a one-off)."""

    def __init__(self, clock, cost_ns=10_000):
        self.clock = clock
        self.cost_ns = cost_ns
        self.calls = []
        self.once = {}  # tick -> cost for that tick only

    def __call__(self, tick, now_ns):
        self.calls.append((tick, now_ns))
        self.clock.advance(self.once.pop(tick, self.cost_ns))


def make(clock, ticker=True, **kw):
    tasks = [TaskSpec("ctrl", 1000, 0, 200), TaskSpec("nav", 500, 1, 100),
             TaskSpec("tlm", 10, 5, 300)]
    fns = {t.name: Recorder(clock) for t in tasks}
    tk = Ticker(P, clock) if ticker else None
    return Executive(1000, tasks, fns, clock, tk, **kw), fns


def test_due_tasks_follow_rate_and_offset():
    c = FakeClock()
    ex, fns = make(c)
    assert ex.run(n_cycles=300) == 300
    assert [t for t, _ in fns["ctrl"].calls] == list(range(300))
    assert [t for t, _ in fns["nav"].calls] == list(range(1, 300, 2))
    assert [t for t, _ in fns["tlm"].calls] == [5, 105, 205]
    # now_ns handed to a task is its own start time on the executive's clock
    assert fns["ctrl"].calls[3][1] == 3 * P
    s = ex.summary()
    assert s["tasks"]["nav"]["runs"] == 150 and s["tasks"]["tlm"]["runs"] == 3
    assert s["tasks"]["tlm"]["interval_us"]["max"] == 100_000.0
    assert s["period_error_us"]["max"] == 0.0
    assert s["overruns"] == 0 and s["slips"] == 0 and s["cycle_overruns"] == 0


def test_one_task_over_budget_once_gives_exactly_one_overrun():
    c = FakeClock()
    ex, fns = make(c)
    fns["nav"].once[41] = 100_001          # budget 100 us, 1 ns over, once
    ex.run(n_cycles=200)
    p = ex.perf
    assert p.task_overruns_total == 1
    assert list(p.task_overruns) == [0, 1, 0]
    assert p.cycle_overruns == 0 and p.slips == 0     # still within the period
    evs = ex.events.drain()
    assert [(e.code, e.tick, e.task_id, e.value, e.limit) for e in evs] == [
        (EV_TASK_OVERRUN, 41, 1, 100, 100)]
    assert "task nav ran 100 us > budget 100 us" in ex.format_event(evs[0])
    assert p.task_compute[1].max_ns == 100_001


def test_stall_of_3_5_periods_is_one_slip_with_3_skipped_ticks():
    c = FakeClock()
    ex, fns = make(c)
    fns["ctrl"].once[10] = 3 * P + P // 2   # tick 10 runs only ctrl: cycle lasts 3.5 periods
    ex.run(n_cycles=100)
    p = ex.perf
    assert (p.slips, p.ticks_skipped, p.cycles_run) == (1, 3, 100)
    assert p.ticks_elapsed == p.cycles_run + p.ticks_skipped == 103
    assert (ex.ticker.slips, ex.ticker.ticks_skipped) == (1, 3)   # ticker agrees
    ticks = [t for t, _ in fns["ctrl"].calls]
    assert ticks[:12] == list(range(11)) + [14]                   # 11, 12, 13 skipped
    assert p.cycle_overruns == 1 and p.task_overruns_total == 1   # ctrl over its budget
    assert p.cycle_compute.max_ns == 3 * P + P // 2
    assert p.cycle_interval.max_ns == 4 * P                       # 10 -> 14
    assert p.period_error.max_ns == 0                             # resumed on the grid
    codes = sorted(e.code for e in ex.events.drain())
    assert codes == sorted([EV_TASK_OVERRUN, EV_CYCLE_OVERRUN, EV_SLIP])
    s = ex.summary()
    assert s["cycles"] == 103 and s["ticks_skipped"] == 3


def test_lockstep_gaps_and_rejections_keep_accounting_exact():
    c = FakeClock()
    ex, _ = make(c, ticker=False)
    results = [ex.run_cycle(t) for t in [7, 8, 9, 12, 12, 11, 13, 20]]
    assert results == [True, True, True, True, False, False, True, True]
    p = ex.perf
    assert (p.cycles_run, p.ticks_skipped, p.slips, p.rejected_ticks) == (6, 2 + 6, 2, 2)
    assert p.ticks_elapsed == 20 - 7 + 1 == p.cycles_run + p.ticks_skipped
    assert p.period_error.count == 0           # no scheduled time given in lockstep
    evs = ex.events.drain()
    rej = [e for e in evs if e.code == EV_TICK_REJECTED]
    assert [(e.tick, e.value) for e in rej] == [(12, 12)]   # second one throttled
    with pytest.raises(RuntimeError, match="needs a ticker"):
        ex.run(1)


def test_non_integer_tick_is_a_clear_error_and_changes_nothing():
    c = FakeClock()
    ex, _ = make(c, ticker=False)
    ex.run_cycle(np.int64(4))
    before = ex.perf.counters.copy(), ex.perf.cycle_interval.count
    with pytest.raises(TypeError, match="integer"):
        ex.run_cycle(5.0)
    assert (ex.perf.counters == before[0]).all() and ex.perf.cycle_interval.count == before[1]
    assert ex.run_cycle(5) and ex.perf.slips == 0


def test_faulting_task_is_counted_and_the_cycle_goes_on():
    c = FakeClock()
    tasks = [TaskSpec("ctrl", 1000, 0, 200), TaskSpec("nav", 500, 1, 100)]

    def bad(tick, now_ns):
        if tick % 2:
            raise ZeroDivisionError("boom")
    nav = Recorder(c)
    ex = Executive(1000, tasks, {"ctrl": bad, "nav": nav}, c, Ticker(P, c))
    ex.run(n_cycles=10)
    assert int(ex.perf.task_faults[0]) == 5 and int(ex.perf.task_runs[0]) == 10
    assert len(nav.calls) == 5                   # later tasks of the cycle still ran
    assert isinstance(ex.last_fault[0], ZeroDivisionError)
    evs = [e for e in ex.events.drain() if e.code == EV_TASK_FAULT]
    assert len(evs) == 1 and "boom" in ex.format_event(evs[0])


def test_reraise_mode_propagates_task_errors():
    c = FakeClock()
    tasks = [TaskSpec("a", 1000, 0, 100)]

    def bad(tick, now_ns):
        raise KeyError("x")
    ex = Executive(1000, tasks, {"a": bad}, c, Ticker(P, c), reraise=True)
    with pytest.raises(KeyError):
        ex.run(1)
    assert int(ex.perf.task_faults[0]) == 1


def test_sustained_overruns_throttle_to_one_event_per_second():
    c = FakeClock()
    tasks = [TaskSpec("hog", 1000, 0, 100)]
    hog = Recorder(c, cost_ns=150_000)          # over budget every cycle, within the period
    ex = Executive(1000, tasks, {"hog": hog}, c, Ticker(P, c))
    ex.run(n_cycles=2500)
    assert ex.perf.task_overruns_total == 2500
    evs = ex.events.drain()
    assert [e.tick for e in evs] == [0, 1000, 2000]
    assert [e.suppressed for e in evs] == [0, 999, 999]


def test_stop_event_and_callable():
    c = FakeClock()
    ex, _ = make(c)
    ev = threading.Event()
    ev.set()
    assert ex.run(stop=ev) == 0
    n = [0]

    def stop():
        n[0] += 1
        return n[0] > 7
    assert ex.run(stop=stop) == 7
    with pytest.raises(TypeError):
        ex.run(stop=42)


def test_table_and_callback_mismatches_are_named():
    c = FakeClock()
    tasks = [TaskSpec("a", 1000, 0, 100)]
    with pytest.raises(ScheduleError, match="task 'a': no callback"):
        Executive(1000, tasks, {}, c)
    with pytest.raises(ScheduleError, match="callback 'b': no such task"):
        Executive(1000, tasks, {"a": print, "b": print}, c)
    with pytest.raises(ScheduleError, match="task 'a': callback is not callable"):
        Executive(1000, tasks, {"a": 3}, c)
    with pytest.raises(ScheduleError, match="ticker period"):
        Executive(1000, tasks, {"a": print}, c, Ticker(2 * P, c))
