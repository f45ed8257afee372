"""Hot-path allocation: 10,000 executive cycles with numpy out= tasks leave no growth."""
import gc
import tracemalloc

import numpy as np
import pytest

from fcs.runtime.executive.clock import FakeClock, MonotonicClock
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.schedule import TaskSpec
from fcs.runtime.executive.ticker import Ticker

P = 1_000_000


def build(clock, ticker):
    x = np.linspace(0.0, 1.0, 16)
    a = np.eye(16) * 0.5
    y = np.empty(16)
    acc = np.zeros(16)

    def ctrl(tick, now_ns):
        np.matmul(a, x, out=y)
        np.add(acc, y, out=acc)
        np.multiply(acc, 0.999, out=acc)
        if tick == 5_000:
            clock.advance(3_500_000) if isinstance(clock, FakeClock) else None  # one stall

    def nav(tick, now_ns):
        np.sin(x, out=y)
        np.clip(y, -0.5, 0.5, out=y)

    def tlm(tick, now_ns):
        np.sum(acc)  # returns a scalar; freed at once

    tasks = [TaskSpec("ctrl", 1000, 0, 300), TaskSpec("nav", 500, 1, 200),
             TaskSpec("tlm", 50, 3, 300)]
    # budget 300 us for ctrl: the fake clock never advances inside tasks except the stall,
    # so there is exactly one overrun + one slip, which exercises the event path too.
    return Executive(1000, tasks, {"ctrl": ctrl, "nav": nav, "tlm": tlm}, clock, ticker)


def measure_growth(run_n):
    run_n(1_000)            # warm-up: first-time paths, caches
    gc.collect()
    tracemalloc.start(5)
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        snap0 = tracemalloc.take_snapshot()
        run_n(10_000)
        gc.collect()
        after, peak = tracemalloc.get_traced_memory()
        snap1 = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    top = snap1.compare_to(snap0, "lineno")[:5]
    return after - before, peak - before, top


@pytest.mark.slow  # thousands of cycles under tracemalloc (3 s)
def test_executive_cycles_do_not_grow_memory_fake_clock():
    clock = FakeClock()
    ex = build(clock, Ticker(P, clock))
    growth, peak, top = measure_growth(lambda n: ex.run(n_cycles=n))
    assert ex.perf.cycles_run == 11_000
    assert ex.perf.slips == 1 and ex.perf.ticks_skipped == 3   # the stall path ran
    # snapshots themselves cost a little; anything per-cycle would be >= 10,000 objects
    assert growth < 4_096, top
    assert peak < 64 * 1024, top


@pytest.mark.slow  # thousands of cycles under tracemalloc (3 s)
def test_run_cycle_on_the_real_clock_does_not_grow_memory():
    clock = MonotonicClock()
    ex = build(clock, None)
    state = {"tick": 0}

    def run_n(n):
        t = state["tick"]
        for k in range(t, t + n):
            ex.run_cycle(k)
        state["tick"] = t + n
    growth, peak, top = measure_growth(run_n)
    assert ex.perf.cycles_run == 11_000 and ex.perf.ticks_skipped == 0
    assert growth < 4_096, top
    assert peak < 64 * 1024, top
