"""Real time: the fcs's ticker phase-locked to the plant's sample grid, and when samples arrive.

The plant sends sample k at its tick k, never before, often a little after (a late wake-up, above
all the first one). The earliest stamp_k - k * period seen so far is the best estimate of the plant's
grid; each tick k runs `phase_us` after it. Moving the ticker's epoch between ticks is allowed and
counts no slip. Arrival times (kernel stamps) relative to the grid go into a histogram
(`sample_arrival_after_grid_us` of the summary): they say how to choose `phase_us`.
"""
from __future__ import annotations

from fcs.law.records import SensorSample
from fcs.runtime.executive.histogram import LatencyHistogram

RELOCK_NS = 20_000   # move the grid only when a sample shows it earlier by more than this


class Pacer:
    def __init__(self, period_ns: int, phase_us: float, sample: SensorSample) -> None:
        self.period_ns = period_ns
        self.phase_ns = int(phase_us * 1000)
        self.sample = sample
        self.grid_ns = 0
        self.relocks = 0
        self.ticker = None
        self.arrival = LatencyHistogram(n_bins=3000, bin_ns=1000)

    def start(self, ticker) -> None:
        """Lock `ticker` to the grid of the present sample (the first one)."""
        s = self.sample
        self.ticker = ticker
        self.grid_ns = s.stamp_ns - s.step * self.period_ns
        ticker.set_epoch(self.grid_ns + self.phase_ns, 0)

    def on_sample(self, rx_mono_ns: int) -> None:
        """A sample was accepted (link callback): record its arrival, re-lock if the grid is earlier."""
        s = self.sample
        if not self.grid_ns:
            return
        self.arrival.record(rx_mono_ns - self.grid_ns - s.step * self.period_ns)
        grid_ns = s.stamp_ns - s.step * self.period_ns
        if grid_ns < self.grid_ns - RELOCK_NS and self.ticker is not None:
            self.grid_ns = grid_ns
            self.ticker.set_epoch(grid_ns + self.phase_ns, 0)
            self.relocks += 1

    def summary(self) -> dict:
        return {"phase_relocks": self.relocks, "phase_us": self.phase_ns / 1000,
                "sample_arrival_after_grid_us": self.arrival.summary_us()}
