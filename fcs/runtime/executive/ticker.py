"""Fixed-rate ticker: waits for absolute deadlines `epoch + (k - tick_at_epoch) * period`.

Deadlines never drift: each is computed from the epoch, not from the last wake-up. The
waiting itself is the clock's: `MonotonicClock` sleeps all but `spin_margin_ns` and spins
the rest (sleep alone wakes 0.1-0.8 ms late on a loaded VM; spinning lands within a few us);
`FakeClock` jumps to the deadline, so the same ticker logic is tested without wall time.

Slips: if, when asked for the next tick (or after waking), the clock is at least one full
period past the next deadline, the ticker does not burst through the missed ticks. It skips
every tick whose deadline has passed (ceil(late / period) of them) and waits for the next
one on the grid. One call of `wait_next()` counts at most one slip, however many ticks it
skips, so its counts agree with the executive's (which sees the jump in tick numbers).
A wake-up late by less than one period is not a slip: that tick runs late (period error).
"""
from __future__ import annotations

from fcs.runtime.executive.clock import MonotonicClock


class Ticker:
    """Yields base ticks at `period_ns` [ns] on `clock`; spin_margin_ns [ns] for real clocks."""

    __slots__ = ("period_ns", "spin_margin_ns", "_clock", "_now", "_epoch_ns", "_tick_at_epoch",
                 "_next_tick", "deadline_ns", "slips", "ticks_skipped", "ticks")

    def __init__(self, period_ns: int, clock=None, spin_margin_ns: int = 300_000) -> None:
        if int(period_ns) != period_ns or period_ns <= 0:
            raise ValueError(f"Ticker: period_ns must be a positive integer, got {period_ns!r}")
        if spin_margin_ns < 0:
            raise ValueError(f"Ticker: spin_margin_ns must be >= 0, got {spin_margin_ns}")
        self.period_ns = int(period_ns)
        self.spin_margin_ns = int(spin_margin_ns)
        self._clock = clock if clock is not None else MonotonicClock()
        self._now = self._clock.now_ns
        self._epoch_ns = None
        self._tick_at_epoch = 0
        self._next_tick = 0
        self.deadline_ns = 0    # scheduled start [ns] of the tick last returned
        self.slips = 0          # wait_next() calls that had to skip ticks
        self.ticks_skipped = 0  # ticks skipped in total
        self.ticks = 0          # ticks returned

    @classmethod
    def for_rate(cls, rate_hz: int, clock=None, spin_margin_ns: int = 300_000) -> "Ticker":
        if rate_hz <= 0 or 1_000_000_000 % rate_hz:
            raise ValueError(f"Ticker: rate {rate_hz} Hz does not give a whole-ns period")
        return cls(1_000_000_000 // rate_hz, clock, spin_margin_ns)

    @property
    def clock(self):
        return self._clock

    def set_epoch(self, epoch_ns: int, tick_at_epoch: int = 0) -> None:
        """Put tick `tick_at_epoch` at time `epoch_ns` [ns] (e.g. the plant's stamp of a step).

        The next tick returned is the first on this grid whose deadline is not yet past
        (no slip is counted for ticks before the (re)start). Safe to call between ticks.
        """
        self._epoch_ns = int(epoch_ns)
        self._tick_at_epoch = int(tick_at_epoch)
        self._next_tick = self._first_tick_not_past(self._now())

    def _first_tick_not_past(self, now_ns: int) -> int:
        behind_ns = now_ns - self._epoch_ns
        if behind_ns <= 0:
            return self._tick_at_epoch
        return self._tick_at_epoch + -(-behind_ns // self.period_ns)

    def deadline_of(self, tick: int) -> int:
        """Scheduled start [ns] of `tick` on the current grid."""
        if self._epoch_ns is None:
            raise RuntimeError("Ticker: no epoch yet (call set_epoch or wait_next first)")
        return self._epoch_ns + (tick - self._tick_at_epoch) * self.period_ns

    def wait_next(self) -> int:
        """Wait for the next tick's deadline and return that tick number.

        Without an epoch the first call starts the grid now (tick 0 at the current time).
        Sets `deadline_ns` to the tick's scheduled start. Allocation-free apart from ints.
        """
        if self._epoch_ns is None:
            self._epoch_ns = self._now()
            self._tick_at_epoch = 0
            self._next_tick = 0
        period = self.period_ns
        tick = self._next_tick
        deadline = self._epoch_ns + (tick - self._tick_at_epoch) * period
        skipped = 0
        while True:
            late = self._now() - deadline
            if late >= period:
                n = -(-late // period)  # every tick whose deadline has passed
                tick += n
                deadline += n * period
                skipped += n
                continue
            if late < 0:
                self._clock.wait_until_ns(deadline, self.spin_margin_ns)
                continue  # re-check: the wake-up itself may have been a period late
            break
        if skipped:
            self.slips += 1
            self.ticks_skipped += skipped
        self._next_tick = tick + 1
        self.deadline_ns = deadline
        self.ticks += 1
        return tick
