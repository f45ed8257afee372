"""The peer's clock against ours: offset, its uncertainty and drift, from the link's own traffic.

On two machines the plant's and the flight computer's CLOCK_MONOTONIC differ (each counts from its
own boot) and run at slightly different rates (crystals: tens of ppm). Nothing that subtracts one
side's stamp from the other's means anything without the offset theta = peer clock - own clock.

Two kinds of one-way bounds pin theta down; the one-way delays are >= 0, so
  * every sensor sample, stamped by the plant when sent and by our kernel when it arrives:
        theta >= stamp_peer - arrival_own                       (a lower bound; 1,000 a second)
  * every TIMESYNC exchange (MAVLink: we send ts1 = our time, the plant answers with tc1 = the
    kernel's arrival time of our request on its clock, fcs.icd.standard):
        theta <= tc1 - ts1                                      (an upper bound; 1 a second)
        theta >= tc1 - t4   (t4: the reply's arrival here)      (a lower bound; loose by the plant's wait)
The fastest sample and the fastest request bound theta from both sides to within the two links'
smallest one-way delays, with no process wait in either (kernel stamps at both arrivals; the waits
a 1 kHz process adds before it answers or reads are outside the bounds, unlike the RTT/2 of a plain
TIMESYNC midpoint, which would carry half the plant's wait of up to a period).

At each exchange the interval [L, U] (L: the largest lower bound of the samples of the last
LOWER_SPAN_NS to 2 x LOWER_SPAN_NS, so that a drift of 100 ppm moves it by 20 us at most; U: this
exchange's upper bound) is kept in a window of WINDOW exchanges. The narrow intervals are those at
most twice the narrowest's width + GOOD_SLACK_NS (an exchange that met a slow moment has a wide
interval and a midpoint off by up to half of it). The estimate is the midpoint of the newest narrow
interval, carried to now along the drift (least-squares slope of the narrow midpoints, once they span
DRIFT_SPAN_S); its uncertainty is that interval's half-width plus |drift| x its age (a stated bound). A new interval that cannot be reconciled with the estimate
(apart by more than both uncertainties and JUMP_NS) means the peer's clock is another one (a restarted
plant on another machine): the window starts again (`offset_jumps`) and the run goes on. Before the
first exchange the offset is the first sample's lower bound (as if its delay were zero).

The estimate drives the flight computer's phase lock (fcs.app.pacer: the plant's sample grid in our
clock) and the one-way figures: the plant->fcs delay of every sample (`downlink_us`, with the
estimate's uncertainty) and the sensor-to-actuator split. On one machine theta = 0 and the estimate
says so to a few microseconds. Off the hot path but `on_sample` (one comparison, one histogram store).
"""
from __future__ import annotations

from fcs.runtime.executive.histogram import LatencyHistogram

WINDOW = 8                      # exchanges kept (8 s at the 1 Hz housekeeping rate)
JUMP_NS = 1_000_000             # an interval this far outside the estimate (beyond both uncertainties): a new clock
GOOD_SLACK_NS = 20_000          # an interval within 2 x the narrowest width + this is a narrow one
LOWER_SPAN_NS = 100_000_000     # the samples' lower bounds are kept in buckets of this span [ns]
DRIFT_SPAN_S = 2.0              # the drift is fitted once the narrow intervals span this long
_NONE = -(1 << 62)


class ClockSync:
    """theta = peer clock - own clock [ns] from samples and TIMESYNC exchanges (see the module docstring)."""

    __slots__ = ("offset_ns", "uncertainty_ns", "drift_ppm", "valid", "exchanges", "intervals", "offset_jumps",
                 "inconsistent", "last_rtt_ns", "min_rtt_ns", "max_rtt_ns", "_lower_ns", "_lower_prev_ns",
                 "_bucket_ns", "_win_t", "_win_lo", "_win_hi", "_n", "_head", "downlink", "first_lower_ns",
                 "on_change", "window")

    def __init__(self, window: int = WINDOW) -> None:
        self.window = int(window)
        self.offset_ns = 0              # the estimate of theta [ns] (0 until the first sample)
        self.uncertainty_ns = -1        # half-width of its interval [ns] (-1: no interval yet)
        self.drift_ppm = 0.0
        self.valid = False              # an estimate exists (a sample or an exchange has come)
        self.exchanges = self.intervals = self.offset_jumps = self.inconsistent = 0
        self.last_rtt_ns = self.min_rtt_ns = self.max_rtt_ns = 0
        self.first_lower_ns = None
        self._lower_ns = _NONE          # the largest lower bound of the samples in this bucket
        self._lower_prev_ns = _NONE     # ... and in the previous one
        self._bucket_ns = 0             # when this bucket started [ns, own clock]
        self._win_t = [0] * self.window     # own time of each interval [ns]; a ring of `window`
        self._win_lo = [0] * self.window
        self._win_hi = [0] * self.window
        self._n = self._head = 0
        self.downlink = LatencyHistogram(n_bins=6000, bin_ns=1000, lo_ns=-1_000_000)   # plant -> fcs [ns]
        self.on_change = None           # callback() when offset_ns changes (the pacer re-locks)

    # -- the bounds ----------------------------------------------------------------------------------
    def on_sample(self, peer_stamp_ns: int, arrival_ns: int) -> None:
        """A sample stamped `peer_stamp_ns` (peer's clock, at sending) arrived at `arrival_ns` (ours)."""
        lower = peer_stamp_ns - arrival_ns
        if arrival_ns - self._bucket_ns > LOWER_SPAN_NS:
            self._lower_prev_ns, self._lower_ns, self._bucket_ns = self._lower_ns, lower, arrival_ns
        elif lower > self._lower_ns:
            self._lower_ns = lower
        if self.uncertainty_ns >= 0:
            self.downlink.record(arrival_ns - peer_stamp_ns + self.offset_ns)
        elif not self.valid:
            self.valid = True
            self.first_lower_ns = lower
            self._set(lower)

    def on_exchange(self, ts1_ns: int, tc1_ns: int, t4_ns: int) -> None:
        """Our request sent at ts1 (ours) arrived at the peer at tc1 (its clock); its reply arrived at t4."""
        if ts1_ns <= 0 or t4_ns < ts1_ns:
            return
        rtt = t4_ns - ts1_ns
        self.exchanges += 1
        self.last_rtt_ns = rtt
        self.min_rtt_ns = rtt if self.exchanges == 1 else min(self.min_rtt_ns, rtt)
        self.max_rtt_ns = max(self.max_rtt_ns, rtt)
        hi = tc1_ns - ts1_ns
        lo = max(self._lower_ns, self._lower_prev_ns, tc1_ns - t4_ns)
        if lo > hi:                     # bounds that cross: a delay below zero is impossible, so a clock moved
            self.inconsistent += 1      # (drift within the window, a stamp taken late): keep the midpoint
            lo, hi = hi, lo
        if self._n and abs((lo + hi) // 2 - self._now_estimate(t4_ns)[0]) > \
                (hi - lo) // 2 + max(self.uncertainty_ns, 0) + JUMP_NS:
            self.offset_jumps += 1      # another clock: start again
            self._n = 0
        i = self._head
        self._win_t[i], self._win_lo[i], self._win_hi[i] = t4_ns, lo, hi
        self._head = (i + 1) % self.window
        self._n = min(self._n + 1, self.window)
        self.intervals += 1
        self.valid = True
        self._update_drift()
        est, unc = self._now_estimate(t4_ns)
        self.uncertainty_ns = unc
        self._set(est)

    # -- the estimate --------------------------------------------------------------------------------
    def _indices(self):
        return [(self._head - 1 - j) % self.window for j in range(self._n)]

    def _narrow(self) -> list[int]:
        """Ring indices of the narrow intervals, newest first."""
        idx = self._indices()
        widths = [self._win_hi[i] - self._win_lo[i] for i in idx]
        limit = 2 * min(widths) + GOOD_SLACK_NS
        return [i for i, w in zip(idx, widths) if w <= limit]

    def _update_drift(self) -> None:
        idx = self._narrow()
        if len(idx) < 3 or (self._win_t[idx[0]] - self._win_t[idx[-1]]) / 1e9 < DRIFT_SPAN_S:
            self.drift_ppm = 0.0
            return
        ts = [self._win_t[i] for i in idx]
        mids = [(self._win_lo[i] + self._win_hi[i]) / 2 for i in idx]
        t0 = ts[-1]
        xs = [(t - t0) / 1e9 for t in ts]
        mx, my = sum(xs) / len(xs), sum(mids) / len(mids)
        sxx = sum((x - mx) ** 2 for x in xs)
        if sxx <= 0:
            return
        slope_ns_per_s = sum((x - mx) * (y - my) for x, y in zip(xs, mids)) / sxx
        self.drift_ppm = slope_ns_per_s / 1e3

    def _now_estimate(self, now_ns: int) -> tuple[int, int]:
        """(estimate, uncertainty) at own time now_ns: the newest narrow interval, carried by the drift."""
        best = self._narrow()[0]
        age_s = max(0, now_ns - self._win_t[best]) / 1e9
        carried = self.drift_ppm * 1e3 * age_s
        mid = (self._win_lo[best] + self._win_hi[best]) // 2 + int(carried)
        return mid, (self._win_hi[best] - self._win_lo[best]) // 2 + int(abs(carried))

    def _set(self, offset_ns: int) -> None:
        if offset_ns != self.offset_ns or not self.intervals:
            self.offset_ns = int(offset_ns)
            if self.on_change is not None:
                self.on_change()

    def to_own_ns(self, peer_ns: int) -> int:
        """A time on the peer's clock as a time on ours [ns]."""
        return peer_ns - self.offset_ns

    # -- results -------------------------------------------------------------------------------------
    def summary(self) -> dict:
        down = self.downlink.summary_us()
        return {"exchanges": self.exchanges, "last_rtt_us": self.last_rtt_ns / 1e3,
                "min_rtt_us": self.min_rtt_ns / 1e3, "max_rtt_us": self.max_rtt_ns / 1e3,
                "offset_us": self.offset_ns / 1e3 if self.valid else None,
                "offset_uncertainty_us": self.uncertainty_ns / 1e3 if self.uncertainty_ns >= 0 else None,
                "drift_ppm": round(self.drift_ppm, 3), "intervals": self.intervals,
                "offset_jumps": self.offset_jumps, "crossed_bounds": self.inconsistent,
                "downlink_one_way_us": down,
                "downlink_one_way_note": "plant send stamp -> fcs kernel arrival, on the fcs's clock with the "
                                         "offset estimate; each figure +- offset_uncertainty_us"}
