"""Fixed-rate executive of the flight computer: clocks, task table, ticker, perf counters.

Nothing here imports sim_bridge. See executive.py for how a cycle runs.
"""
from fcs.executive.clock import FakeClock, LockstepClock, MonotonicClock, monotonic_ns
from fcs.executive.events import Event, EventRing, WarnThrottle
from fcs.executive.executive import Executive
from fcs.executive.histogram import LatencyHistogram
from fcs.executive.perf import PerfCounters
from fcs.executive.schedule import ScheduleError, ScheduleInfo, TaskSpec, validate_schedule
from fcs.executive.ticker import Ticker

__all__ = [
    "Event", "EventRing", "Executive", "FakeClock", "LatencyHistogram", "LockstepClock",
    "MonotonicClock", "PerfCounters", "ScheduleError", "ScheduleInfo", "TaskSpec", "Ticker",
    "WarnThrottle", "monotonic_ns", "validate_schedule",
]
