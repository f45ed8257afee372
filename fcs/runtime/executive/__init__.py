"""Fixed-rate executive of the flight computer: clocks, task table, ticker, perf counters.

Nothing here imports sim_bridge. See executive.py for how a cycle runs.
"""
from fcs.runtime.executive.clock import FakeClock, MonotonicClock, monotonic_ns
from fcs.runtime.executive.events import Event, WarningRing, WarnThrottle
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.runtime.executive.perf import PerfCounters
from fcs.runtime.executive.schedule import ScheduleError, ScheduleInfo, TaskSpec, validate_schedule
from fcs.runtime.executive.ticker import Ticker

__all__ = [
    "Event", "WarningRing", "Executive", "FakeClock", "LatencyHistogram", "MonotonicClock", "PerfCounters", "ScheduleError", "ScheduleInfo", "TaskSpec", "Ticker",
    "WarnThrottle", "monotonic_ns", "validate_schedule",
]
