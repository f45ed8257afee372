"""Clocks for the executive, all in integer nanoseconds.

Every clock has `now_ns() -> int` and `wait_until_ns(deadline_ns, spin_margin_ns) -> None`
(returns once `now_ns() >= deadline_ns`). The real clock sleeps with clock_nanosleep to an absolute
deadline and spins at most the margin (fcs.runtime.executive.sleep).

The one real time base is `monotonic_ns()` (= `time.monotonic_ns`, CLOCK_MONOTONIC on Linux).
It is system-wide, so the plant and the flight computer can stamp sensor samples and actuator
commands with it and subtract each other's stamps for cross-process latency. `perf_counter_ns`
reads the same clock on Linux (CPython 3.11); `monotonic_ns` was picked because its contract
(never adjusted, one clock for all processes on Linux) is the one the latency figures rely on.
"""
from __future__ import annotations

import time

from fcs.runtime.executive.sleep import sleep_then_spin_until_ns, sleep_until_ns

# The module-level time base used everywhere (fcs and plant): CLOCK_MONOTONIC [ns].
monotonic_ns = time.monotonic_ns


def sleep_until_own_ns(deadline_ns: int) -> None:
    """clock_nanosleep to `deadline_ns` of this module's `monotonic_ns` (the kernel sleeps on the raw
    CLOCK_MONOTONIC: the deadline is carried over by the two clocks' difference, zero unless a test
    shifts this module's time base)."""
    sleep_until_ns(deadline_ns - monotonic_ns() + time.monotonic_ns())


class MonotonicClock:
    """Real time: CLOCK_MONOTONIC [ns]; waits by sleeping to an absolute deadline, then spinning the margin."""

    __slots__ = ("now_ns",)

    def __init__(self) -> None:
        # Bound builtin: reading the clock costs no Python frame on the hot path.
        self.now_ns = monotonic_ns

    def wait_until_ns(self, deadline_ns: int, spin_margin_ns: int = 50_000) -> None:
        """Sleep to `deadline_ns - spin_margin_ns`, then spin until the clock reaches `deadline_ns`."""
        sleep_then_spin_until_ns(deadline_ns, spin_margin_ns, monotonic_ns, sleep_until_own_ns)


class FakeClock:
    """Test clock [ns]: time moves only through advance()/set() and waiting.

    wait_until_ns() jumps straight to the deadline (no sleep) plus an optional one-shot
    extra delay queued by `delay_next_wake(ns)`, which models a late OS wake-up.
    """

    __slots__ = ("_t_ns", "_extra_wake_ns", "waits")

    def __init__(self, start_ns: int = 0) -> None:
        if start_ns < 0:
            raise ValueError(f"FakeClock: start_ns must be >= 0, got {start_ns}")
        self._t_ns = int(start_ns)
        self._extra_wake_ns = 0
        self.waits = 0  # number of wait_until_ns calls that had to wait

    def now_ns(self) -> int:
        return self._t_ns

    def advance(self, ns: int) -> None:
        """Move time forward by `ns` [ns] (>= 0)."""
        if ns < 0:
            raise ValueError(f"FakeClock.advance: ns must be >= 0, got {ns}")
        self._t_ns += int(ns)

    def set(self, ns: int) -> None:
        """Set the time to `ns` [ns]; a monotonic clock never goes back, so that is an error."""
        if ns < self._t_ns:
            raise ValueError(f"FakeClock.set: cannot go back from {self._t_ns} to {ns} ns")
        self._t_ns = int(ns)

    def delay_next_wake(self, ns: int) -> None:
        """Make the next wait wake `ns` [ns] after its deadline (a late OS wake-up)."""
        if ns < 0:
            raise ValueError(f"FakeClock.delay_next_wake: ns must be >= 0, got {ns}")
        self._extra_wake_ns = int(ns)

    def wait_until_ns(self, deadline_ns: int, spin_margin_ns: int = 0) -> None:
        if deadline_ns > self._t_ns:
            self.waits += 1
            self._t_ns = deadline_ns + self._extra_wake_ns
            self._extra_wake_ns = 0
