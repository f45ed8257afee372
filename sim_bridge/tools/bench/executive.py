"""Real-time bench: `python -m sim_bridge.tools.bench.executive [seconds] [rate_hz] [--rt]`.

Measures the empty-loop floor, then runs the executive on the real ticker with a ~50 us
dummy task (numpy work into preallocated buffers, then a spin to 50 us) at `rate_hz`, and
prints the timing table. `--rt` first tries SCHED_FIFO (else nice) for the loop thread and
prints what took effect; the floor and the run then both use it. Figures depend on the
machine's load; nothing here asserts them.
"""
from __future__ import annotations

import sys

import numpy as np

from fcs.runtime.executive.clock import MonotonicClock, monotonic_ns
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.floor import measure_spin_floor
from fcs.runtime.executive.realtime import (LoopGc, PriorityResult, collect_since_freeze, raise_priority,
                                            restore_priority)
from fcs.runtime.executive.report import format_timing_table, timing_report
from fcs.runtime.executive.schedule import TaskSpec
from fcs.runtime.executive.ticker import Ticker


def make_dummy_task(work_us: int = 50):
    """A task fn(tick, now_ns) doing small numpy work with out= and spinning to `work_us`."""
    a = np.ones((8, 8))
    b = np.empty((8, 8))
    work_ns = int(work_us) * 1000

    def dummy(tick: int, now_ns: int) -> None:
        np.matmul(a, a, out=b)
        np.multiply(b, 0.125, out=b)
        end = now_ns + work_ns
        while monotonic_ns() < end:
            pass
    return dummy


def run_bench(duration_s: float = 5.0, rate_hz: int = 1000, work_us: int = 50,
              floor_s: float = 2.0, spin_margin_us: int = 300,
              rt: bool = False) -> tuple[dict, str]:
    """Floor for `floor_s` [s], then the executive for `duration_s` [s]; returns (report, table).

    rt: raise the calling thread's priority for both (restored afterwards).
    """
    prio = raise_priority() if rt else None
    try:
        return _run(duration_s, rate_hz, work_us, floor_s, spin_margin_us, prio)
    finally:
        if prio is not None:
            restore_priority(prio)


def _run(duration_s: float, rate_hz: int, work_us: int, floor_s: float, spin_margin_us: int,
         prio: PriorityResult | None) -> tuple[dict, str]:
    floor = measure_spin_floor(rate_hz, floor_s, spin_margin_us)
    clock = MonotonicClock()
    ticker = Ticker.for_rate(rate_hz, clock, spin_margin_us * 1000)
    tasks = [TaskSpec("dummy", rate_hz, 0, budget_us=4 * work_us),
             TaskSpec("gc", 1, rate_hz // 2, budget_us=500)]
    ex = Executive(rate_hz, tasks, {"dummy": make_dummy_task(work_us), "gc": collect_since_freeze},
                   clock, ticker)
    with LoopGc():
        ex.run(n_cycles=int(duration_s * rate_hz))
    rt_detail = "not requested" if prio is None else prio.detail
    rep = timing_report(ex, floor=floor, extra={"priority": rt_detail})
    return rep, format_timing_table(rep) + f"\n  priority: {rt_detail}"


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    rt = "--rt" in argv
    args = [a for a in argv if a != "--rt"]
    duration_s = float(args[0]) if args else 5.0
    rate_hz = int(args[1]) if len(args) > 1 else 1000
    _, table = run_bench(duration_s, rate_hz, rt=rt)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
