"""The machine's jitter floor: the ticker alone, no work, the same waiting and policy as the loops.

Reports quote the executive's period error as a ratio to this floor, so a figure means "how much
worse than an empty loop on this machine right now". `hsv timing` measures it twice, in a process of
its own with the run's real-time policy (fcs.runtime.executive.rt_policy: SCHED_FIFO, memory locked,
clock_nanosleep to absolute deadlines, the plant's short spin): for a few seconds before the run (the
period-error floor), and during the whole run at one priority below the loops (its wake-ups more than
1 ms late are the machine's own stalls in that run: the plant's slips are judged against them). Each
miss's time is kept (CLOCK_MONOTONIC, the first MISS_TIMES of them), so a report can tell the loops'
slips that came with a stall of the machine from those that came without one.

    python -m fcs.runtime.executive.floor --seconds 5 --rate 1000 --spin-margin-us 50 \\
        [--rt-priority 49 | --no-rt] [--until-file PATH] --out floor.json
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from array import array

from fcs.runtime.executive.clock import MonotonicClock
from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.runtime.executive.ticker import Ticker

MISS_NS = 1_000_000     # a wake-up this late is a miss: the loop would have slipped a tick
MISS_TIMES = 4096       # misses whose times are kept


def measure_spin_floor(rate_hz: int, duration_s: float, spin_margin_us: int = 50, clock=None,
                       stop=None) -> dict:
    """Run an empty loop at `rate_hz` [Hz] for `duration_s` [s] of ticks (or until `stop()` says so, checked
    every 100 ticks); return period_error_us {count, min, mean, p50, p99, max, ...}, ticks, slips,
    ticks_skipped, misses_over_1ms (wake-ups 1 ms or more after their deadline, slips included) and
    miss_mono_ns (when the first MISS_TIMES of them woke [ns, the clock's time base]).

    clock: MonotonicClock by default (real time); a FakeClock makes it instant and exact.
    Allocation-free inside the loop; the histogram is 1 us bins up to two periods.
    """
    if rate_hz <= 0 or duration_s <= 0:
        raise ValueError(f"measure_spin_floor needs rate_hz > 0 and duration_s > 0, "
                         f"got {rate_hz}, {duration_s}")
    clock = clock if clock is not None else MonotonicClock()
    ticker = Ticker.for_rate(int(rate_hz), clock, spin_margin_us * 1000)
    hist = LatencyHistogram(n_bins=2 * ticker.period_ns // 1000, bin_ns=1000)
    n_ticks = max(1, int(round(rate_hz * duration_s)))
    now = clock.now_ns
    record = hist.record
    first = ticker.wait_next()
    record(now() - ticker.deadline_ns)
    last = first
    misses = 0
    slips_seen = 0
    miss_at = memoryview(array("q", bytes(8 * MISS_TIMES)))
    while last - first + 1 < n_ticks:
        last = ticker.wait_next()
        t = now()
        late = t - ticker.deadline_ns
        record(late)
        if late >= MISS_NS or ticker.slips != slips_seen:
            if misses < MISS_TIMES:
                miss_at[misses] = t
            misses += 1
            slips_seen = ticker.slips
        if stop is not None and last % 100 == 0 and stop():
            break
    return {
        "rate_hz": int(rate_hz),
        "duration_s": (last - first + 1) / rate_hz,
        "spin_margin_us": spin_margin_us,
        "ticks": last - first + 1,
        "ticks_run": ticker.ticks,
        "slips": ticker.slips,
        "ticks_skipped": ticker.ticks_skipped,
        "misses_over_1ms": misses,
        "miss_mono_ns": miss_at[:min(misses, MISS_TIMES)].tolist(),
        "period_error_us": hist.summary_us(),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m fcs.runtime.executive.floor", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--rate", type=int, default=1000)
    p.add_argument("--spin-margin-us", type=int, default=50)
    p.add_argument("--rt-priority", type=int, default=49)
    p.add_argument("--no-rt", action="store_true")
    p.add_argument("--until-file", help="stop early once this file exists (checked every 100 ms)")
    p.add_argument("--out", required=True)
    a = p.parse_args(argv)
    from fcs.runtime.executive.rt_policy import apply_loop_policy
    from fcs.runtime.process.files import write_json_atomic
    status = apply_loop_policy(not a.no_rt, a.rt_priority)
    stop = (lambda: os.path.exists(a.until_file)) if a.until_file else None
    out = measure_spin_floor(a.rate, a.seconds, a.spin_margin_us, stop=stop)
    out["realtime_policy"] = status.summary()
    write_json_atomic(a.out, out)
    print(json.dumps({"misses_over_1ms": out["misses_over_1ms"], "policy": status.line}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
