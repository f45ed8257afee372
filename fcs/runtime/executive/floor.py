"""The machine's jitter floor: the ticker alone, no work, same sleep-then-spin waiting.

Reports quote the executive's period error as a ratio to this floor, so a figure means
"how much worse than an empty loop on this machine right now".
"""
from __future__ import annotations

from fcs.runtime.executive.clock import MonotonicClock
from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.runtime.executive.ticker import Ticker


def measure_spin_floor(rate_hz: int, duration_s: float, spin_margin_us: int = 300,
                       clock=None) -> dict:
    """Run an empty loop at `rate_hz` [Hz] for `duration_s` [s] of ticks; return a dict with
    period_error_us {count, min, mean, p50, p99, max, ...}, ticks, slips, ticks_skipped.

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
    while last - first + 1 < n_ticks:
        last = ticker.wait_next()
        record(now() - ticker.deadline_ns)
    return {
        "rate_hz": int(rate_hz),
        "duration_s": (last - first + 1) / rate_hz,
        "spin_margin_us": spin_margin_us,
        "ticks": last - first + 1,
        "ticks_run": ticker.ticks,
        "slips": ticker.slips,
        "ticks_skipped": ticker.ticks_skipped,
        "period_error_us": hist.summary_us(),
    }
