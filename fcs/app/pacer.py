"""Real time: the flight computer's cycles start on fresh data, with a deadline on its own clock.

As PX4 runs its rate controller on the gyro's publication, cycle k starts as soon as the plant's
sample k has arrived; the process sleeps in ppoll meanwhile (it never spins). Only if the sample is
not there by the cycle's deadline does cycle k start without it, on the newest sample there is: a
*stale cycle*. The sample, when it comes, is a *late sample* (counted apart: one late sample can be
used by the next cycle, or superseded by its successor).

The grid and the deadlines are this process's own: the grid is the lower envelope of the samples'
arrival times (kernel receive stamps on CLOCK_MONOTONIC, minus step x period), i.e. the earliest
a sample has ever come after its step began; sample k is expected at grid + k x period and cycle k's
deadline is `deadline_us` after that. Nothing of the plant's clock is used, so the two may run on
different machines (the envelope follows a drift between the two clocks: it moves earlier at once and
later over two blocks of BLOCK samples). Arrivals relative to the grid go into a histogram
(`sample_arrival_after_grid_us`): they say how to choose the deadline.

Its clock is the process's time base (fcs.runtime.executive.clock.monotonic_ns: CLOCK_MONOTONIC itself,
unless a test shifts it), as the endpoint's arrival stamps are; ppoll's deadlines are carried over to the
kernel's clock by the two clocks' difference (`wait_own_until_ns`: the kernel's own wait when unshifted). `wait_next()` is the ticker the executive runs on: it returns the tick of the cycle to run (the
newest sample's step if that is ahead: after a stall the law runs on its own sample's time, and the
ticks in between are one slip; if even the newest sample read is older than the clock's tick, whose
deadline has passed, the clock's tick, stale) and sets `deadline_ns` to that tick's grid time (the executive's
period error is the start's lateness after it). It reads one datagram at a time and stops as soon as
the sample is in, unless the next one is already due (then a backlog is read, and the newest sample
wins): no read that finds the socket empty on the usual cycle. Reads are bounded: WAIT_READS per wait
(a flood costs a bounded time, then the wait sleeps to its deadline).
The phase ring (fcs.runtime.executive.phases) gets the wait, wake and receive marks of each cycle.
"""
from __future__ import annotations

import time

from fcs.icd.endpoint import NONE, RX_PER_CYCLE
from fcs.runtime.executive import phases as P
from fcs.runtime.executive.clock import monotonic_ns
from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.runtime.executive.sleep import wait_readable_until_ns


def _wait_shifted(fd: int, deadline_ns: int) -> bool:
    """wait_readable_until_ns with a deadline on this process's (test-shifted) time base."""
    return wait_readable_until_ns(fd, deadline_ns - monotonic_ns() + time.monotonic_ns())


# the wait to a deadline of the process's time base: the kernel's own when the time base is unshifted
wait_own_until_ns = wait_readable_until_ns if monotonic_ns is time.monotonic_ns else _wait_shifted

BLOCK = 512                       # samples per block of the grid's lower envelope
WAIT_READS = 3 * RX_PER_CYCLE     # datagrams read at most per wait
_FAR = 1 << 62


class SamplePacer:
    """Ticks on the plant's samples (see the module docstring); `link` is the PlantLink (or any link with
    handle(n), sample, have_new, ep.recv_nowait(), ep.fileno(), ep.pending() and an `on_sample` hook)."""

    def __init__(self, period_ns: int, deadline_us: float, link, perf=None, ring: P.PhaseRing | None = None,
                 spin_margin_ns: int = 0, now_ns=None, wait_readable=None) -> None:
        self.period_ns = int(period_ns)
        self.deadline_offset_ns = int(deadline_us * 1000)
        self.spin_margin_ns = int(spin_margin_ns)
        self.link = link
        self.perf = perf                  # the executive's counters: late samples are counted there
        self.ring = ring
        self._now = now_ns if now_ns is not None else monotonic_ns
        self._wait = wait_readable if wait_readable is not None else wait_own_until_ns
        self._fd = link.ep.fileno()
        self.grid_ns = None               # expected arrival of sample 0 [ns, own CLOCK_MONOTONIC]
        self._blk_min = self._prev_min = _FAR
        self._blk_n = 0
        self.grid_moves_later = 0
        self.deadline_ns = 0              # grid time of the tick last returned [ns]
        self._next = 0                    # the tick expected next
        self._last_tick = -1              # the tick last returned
        self._arrival_ns = 0              # kernel stamp of the newest accepted sample
        self._started = False
        self.ticks = 0
        self.fresh_ticks = 0              # started on their own sample
        self.stale_ticks = 0              # started at their deadline without it
        self.late_samples = 0             # arrived after their cycle had started without them
        self.flood_waits = 0              # waits that hit the read budget and slept to the deadline
        self.arrival = LatencyHistogram(n_bins=3000, bin_ns=1000)
        link.on_sample = self.on_sample

    # -- arrivals (the link calls this for every accepted sample) ---------------------------------------
    def on_sample(self, rx_mono_ns: int) -> None:
        step = self.link.sample.step
        self._arrival_ns = rx_mono_ns
        offset = rx_mono_ns - step * self.period_ns
        if self.grid_ns is None or offset < self.grid_ns:
            self.grid_ns = offset          # earlier than ever: the grid moves at once
        if offset < self._blk_min:
            self._blk_min = offset
        self._blk_n += 1
        if self._blk_n == BLOCK:           # the envelope of the last two blocks: it can move later too
            env = min(self._prev_min, self._blk_min)
            if env > self.grid_ns:
                self.grid_ns = env
                self.grid_moves_later += 1
            self._prev_min, self._blk_min, self._blk_n = self._blk_min, _FAR, 0
        self.arrival.record(rx_mono_ns - self.grid_ns - step * self.period_ns)
        if step <= self._last_tick:        # its cycle has started (stale) already
            self.late_samples += 1
            if self.perf is not None:
                self.perf.note_late_sample()

    def start(self) -> None:
        """The first sample is here (hello_until_first_sample): the first tick is its step."""
        self._next = self.link.sample.step

    # -- the ticker -------------------------------------------------------------------------------------
    def wait_next(self) -> int:
        """Wait for the next cycle's sample or its deadline; returns the tick to run."""
        now = self._now()
        ring = self.ring
        if ring is not None:
            row, j = ring.row, ring.j
            if self._started:
                row[j + P.M_END] = now
                ring.commit()
                row, j = ring.row, ring.j
            row[j + P.M_WAIT_START] = now
        self._started = True
        link, period = self.link, self.period_ns
        k = self._next
        woke = now
        reads = 0
        ep = link.ep
        recv, handle = ep.recv_nowait, link.handle
        while True:
            while reads < WAIT_READS:           # read until the sample is in (and no newer one can be queued)
                n = recv()
                if n == NONE:
                    break
                reads += 1
                if n >= 0:
                    handle(n)
                    if link.have_new and link.sample.step >= k and \
                            self._now() < self.grid_ns + (link.sample.step + 1) * period:
                        break
            s = link.sample
            if link.have_new and s.step >= k:
                # after a stall longer than the socket's backlog reaches (it keeps the oldest samples and
                # drops the newest), the newest sample read may be older than the clock's tick: the cycle
                # then runs at the clock's tick, stale, so the stall is counted whole and no command goes
                # out for a time already past
                now = self._now()
                behind = (now - self.grid_ns - self.deadline_offset_ns) // period
                tick, fresh = (behind, False) if behind > s.step else (s.step, True)
                break
            deadline = self.grid_ns + k * period + self.deadline_offset_ns
            now = self._now()
            if now >= deadline:
                late = now - deadline
                tick, fresh = (k + late // period if late >= period else k), False
                break
            if reads >= WAIT_READS:            # the read budget is spent (a flood): sleep to the deadline
                self.flood_waits += 1
                self._wait(-1, deadline)
            elif self._wait(self._fd, deadline - self.spin_margin_ns):
                woke = self._now()
            elif self.spin_margin_ns:
                while self._now() < deadline and not ep.pending():
                    pass
                woke = self._now()
        decoded = now                  # both ways out of the loop read the clock just before leaving it
        if ring is not None:
            if fresh:
                arrived = min(max(self._arrival_ns, row[j + P.M_WAIT_START]), decoded)
                woke = min(max(woke, arrived), decoded)
            else:
                arrived = woke = decoded
            row[j + P.M_ARRIVED] = arrived
            row[j + P.M_WOKE] = woke
            row[j + P.M_DECODED] = decoded
        self.ticks += 1
        if fresh:
            self.fresh_ticks += 1
        else:
            self.stale_ticks += 1
        self._last_tick = tick
        self._next = tick + 1
        self.deadline_ns = self.grid_ns + tick * period
        return tick

    def summary(self) -> dict:
        return {"deadline_us": self.deadline_offset_ns / 1000, "ticks": self.ticks,
                "fresh_ticks": self.fresh_ticks, "stale_ticks": self.stale_ticks,
                "late_samples_after_deadline": self.late_samples, "flood_waits": self.flood_waits,
                "grid_moves_later": self.grid_moves_later,
                "sample_arrival_after_grid_us": self.arrival.summary_us()}
