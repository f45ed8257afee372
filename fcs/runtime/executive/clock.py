"""Clocks for the executive, all in integer nanoseconds.

Every clock has `now_ns() -> int` and `wait_until_ns(deadline_ns, spin_margin_ns) -> None`
(returns once `now_ns() >= deadline_ns`). The real clock sleeps with clock_nanosleep to an absolute
deadline and spins at most the margin (fcs.runtime.executive.sleep).

The one real time base is `monotonic_ns()` (= `time.monotonic_ns`, CLOCK_MONOTONIC on Linux).
It is one clock for all processes of a machine, but the plant and the flight computer may run on two
machines: nothing subtracts one process's stamp from the other's without the offset the link
estimates (fcs.icd.clock_sync); `perf_counter_ns` reads the same clock on Linux (CPython 3.11).

TEST ONLY: HSV_TEST_ONLY_CLOCK_SHIFT="OFFSET_NS[,DRIFT_PPM]" shifts every reading of this process's
`monotonic_ns` by OFFSET_NS (and lets it run DRIFT_PPM fast from the import on), as if the process ran
on a machine with another clock; read here only, once, at import. The tests of the clock offset
estimate use it (tests/sim_bridge/tools/test_two_machines.py); never set it for a real run.
"""
from __future__ import annotations

import os
import sys
import time

from fcs.runtime.executive.sleep import sleep_then_spin_until_ns, sleep_until_ns

TEST_CLOCK_SHIFT_ENV = "HSV_TEST_ONLY_CLOCK_SHIFT"


def _test_shift(spec: str | None) -> tuple[int, float] | None:
    """(offset [ns], drift [ppm]) of the test-only variable, None if unset; exits 2 naming it if malformed."""
    if not spec:
        return None
    try:
        parts = [p.strip() for p in spec.split(",")]
        if len(parts) > 2:
            raise ValueError
        offset_ns, drift_ppm = int(parts[0]), float(parts[1]) if len(parts) == 2 else 0.0
        if not (abs(offset_ns) < 10**17 and abs(drift_ppm) <= 1000.0):
            raise ValueError
    except ValueError:
        print(f"error: {TEST_CLOCK_SHIFT_ENV}={spec!r}: expected OFFSET_NS[,DRIFT_PPM] (integer ns, |ppm| <= 1000); "
              f"a test-only variable", file=sys.stderr)
        raise SystemExit(2) from None
    return offset_ns, drift_ppm


def _time_base():
    shift = _test_shift(os.environ.get(TEST_CLOCK_SHIFT_ENV))
    if shift is None:
        return time.monotonic_ns        # the bound builtin: no Python frame per reading
    offset_ns, drift_ppm = shift
    raw, t0 = time.monotonic_ns, time.monotonic_ns()
    ppb = int(round(drift_ppm * 1000))

    def shifted_monotonic_ns() -> int:
        t = raw()
        return t + offset_ns + (t - t0) * ppb // 1_000_000_000
    return shifted_monotonic_ns


# The module-level time base used everywhere (fcs and plant): CLOCK_MONOTONIC [ns].
monotonic_ns = _time_base()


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
