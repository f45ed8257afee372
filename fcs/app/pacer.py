"""Real time: the fcs's ticker phase-locked to the plant's sample grid, and when samples arrive.

The plant sends sample k at its tick k, never before, often a little after (a late wake-up, above
all the first one). The earliest stamp_k - k * period seen so far is the best estimate of the plant's
grid; each tick k runs `phase_us` after it. Moving the ticker's epoch between ticks is allowed and
counts no slip. Arrival times (kernel stamps) relative to the grid go into a histogram
(`sample_arrival_after_grid_us` of the summary): they say how to choose `phase_us`.

Two machines (issue 21): the stamps are on the plant's clock. The grid is kept on that clock (the
plant's ticker keeps it there) and put on ours with the link's offset estimate (`clock`, a
fcs.icd.clock_sync.ClockSync); when the estimate moves (1 Hz, following the drift between the two
clocks), the ticker is re-locked (`offset_relocks`). A move later never makes the tick in progress due
again: it goes only as far as that tick has run, the rest at the next samples. On one machine the
offset is zero.
"""
from __future__ import annotations

from fcs.law.records import SensorSample
from fcs.runtime.executive.histogram import LatencyHistogram

RELOCK_NS = 20_000   # move the grid only when a sample shows it earlier by more than this


class Pacer:
    def __init__(self, period_ns: int, phase_us: float, sample: SensorSample, clock=None) -> None:
        self.period_ns = period_ns
        self.phase_ns = int(phase_us * 1000)
        self.sample = sample
        self.grid_ns = 0                # the plant's grid on the plant's clock [ns]
        self.epoch_ns = 0               # the ticker's epoch (tick 0) on our clock [ns]
        self.relocks = 0
        self.offset_relocks = 0
        self.ticker = None
        self.clock = clock              # ClockSync (plant clock - ours), or None: one clock
        if clock is not None:
            clock.on_change = self.on_offset_change
        self.arrival = LatencyHistogram(n_bins=3000, bin_ns=1000)

    def _own(self, plant_ns: int) -> int:
        """A time on the plant's clock on ours."""
        return plant_ns - self.clock.offset_ns if self.clock is not None else plant_ns

    def start(self, ticker) -> None:
        """Lock `ticker` to the grid of the present sample (the first one)."""
        s = self.sample
        self.ticker = ticker
        self.grid_ns = s.stamp_ns - s.step * self.period_ns
        self.epoch_ns = self._own(self.grid_ns) + self.phase_ns
        ticker.set_epoch(self.epoch_ns, 0)

    def on_offset_change(self) -> None:
        """The offset estimate moved: the same plant grid, at its new place on our clock."""
        if self.ticker is not None and self.grid_ns:
            self.offset_relocks += 1
            self._lock()

    def _lock(self) -> None:
        """The ticker's epoch to the plant's grid on our clock; a move later at most as far as the tick
        in progress has run (it must not become due again)."""
        t = self.ticker
        target = self._own(self.grid_ns) + self.phase_ns
        if target > self.epoch_ns and t.ticks:
            room = t.clock.now_ns() - t.deadline_ns - 1
            if target - self.epoch_ns > room:
                target = self.epoch_ns + max(0, room)
        if target != self.epoch_ns:
            self.epoch_ns = target
            t.set_epoch(target, 0)

    def on_sample(self, rx_mono_ns: int) -> None:
        """A sample was accepted (link callback): record its arrival, re-lock if the grid is earlier."""
        s = self.sample
        if not self.grid_ns:
            return
        self.arrival.record(rx_mono_ns - self._own(self.grid_ns) - s.step * self.period_ns)
        grid_ns = s.stamp_ns - s.step * self.period_ns
        if self.ticker is None:
            return
        if grid_ns < self.grid_ns - RELOCK_NS:
            self.grid_ns = grid_ns
            self.relocks += 1
            self._lock()
        elif self.epoch_ns != self._own(self.grid_ns) + self.phase_ns:
            self._lock()                # the rest of a move later

    def summary(self) -> dict:
        return {"phase_relocks": self.relocks, "offset_relocks": self.offset_relocks, "phase_us": self.phase_ns / 1000,
                "sample_arrival_after_grid_us": self.arrival.summary_us()}
