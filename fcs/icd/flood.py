"""Flood watch of one endpoint: per-source rates of what is not the peer's traffic, and a throttled warning.

Called at the caller's rate (about 1 Hz, off the 1 kHz path; rates use the wall time between calls). "Unwanted" datagrams are those the peer did
not send: read from other sources (counted per source by the endpoint) plus those the kernel dropped
at the socket (its peer-only filter, a full queue: the count comes with the next datagram read,
SO_RXQ_OVFL; if none came in the period, fcs.icd.endpoint reads it from /proc/net/udp, about 30 us). Above FLOOD_HZ unwanted datagrams per second (twice the HIL link's own
rate) the endpoint is flooded: `update()` says FLOOD_START once, FLOOD_ONGOING at most every
REPEAT_S while it lasts, FLOOD_END when a period is below the threshold again; the node turns these
into events and log lines. `summary()` gives the episodes, the peak rate and the sources seen.
"""
from __future__ import annotations

import time

FLOOD_HZ = 2000.0
REPEAT_S = 10.0
QUIET, FLOOD_START, FLOOD_ONGOING, FLOOD_END = 0, 1, 2, 3


class FloodMonitor:
    __slots__ = ("ep", "threshold_hz", "unwanted_hz", "kernel_drop_hz", "top_source", "flooding", "episodes",
                 "peak_hz", "_prev_drops", "_prev_other", "_prev_in", "_prev_sources", "_since_told_s", "_t_prev")

    def __init__(self, ep, threshold_hz: float = FLOOD_HZ) -> None:
        self.ep = ep
        self.threshold_hz = threshold_hz
        self.unwanted_hz = 0.0        # other sources + kernel drops, last period [1/s]
        self.kernel_drop_hz = 0.0
        self.top_source = ""          # the non-peer source with the most datagrams read in the last period
        self.flooding = False
        self.episodes = 0
        self.peak_hz = 0.0
        self._prev_drops = self._prev_other = self._prev_in = 0
        self._prev_sources: dict = {}
        self._since_told_s = 0.0
        self._t_prev = time.monotonic()

    def update(self) -> int:
        """Rates since the last call (wall time: in lockstep the 1 Hz task runs at the simulation's
        speed); QUIET, FLOOD_START, FLOOD_ONGOING (throttled) or FLOOD_END."""
        ep = self.ep
        now = time.monotonic()
        period_s = max(1e-3, now - self._t_prev)
        self._t_prev = now
        # the drop count came with the datagrams read (SO_RXQ_OVFL); /proc/net/udp only if none came
        drops = ep.kernel_drops if ep.datagrams_in != self._prev_in else ep.read_kernel_drops()
        self._prev_in = ep.datagrams_in
        other = ep.others_in + ep.foreign_in
        d_drops, d_other = drops - self._prev_drops, other - self._prev_other
        self._prev_drops, self._prev_other = drops, other
        self.kernel_drop_hz = d_drops / period_s
        self.unwanted_hz = (d_drops + d_other) / period_s
        self.peak_hz = max(self.peak_hz, self.unwanted_hz)
        self._top(ep)
        if self.unwanted_hz > self.threshold_hz:
            if not self.flooding:
                self.flooding, self._since_told_s = True, 0.0
                self.episodes += 1
                return FLOOD_START
            self._since_told_s += period_s
            if self._since_told_s >= REPEAT_S:
                self._since_told_s = 0.0
                return FLOOD_ONGOING
            return QUIET
        if self.flooding:
            self.flooding = False
            return FLOOD_END
        return QUIET

    def _top(self, ep) -> None:
        best, best_n = "", 0
        prev = self._prev_sources
        for src, n in ep.sources.items():
            d = n - prev.get(src, 0)
            if src != ep.peer and d > best_n:
                best, best_n = f"{src[0]}:{src[1]}", d
        prev.update(ep.sources)
        self.top_source = best if best_n else ("(dropped by the kernel)" if self.kernel_drop_hz else "")

    def describe(self) -> str:
        """One log line of the present state."""
        return (f"{self.unwanted_hz:.0f} unwanted datagrams/s at port {self.ep.port} ({self.kernel_drop_hz:.0f}/s "
                f"dropped by the kernel; top source read: {self.top_source or '-'})")

    def summary(self) -> dict:
        return {"threshold_hz": self.threshold_hz, "episodes": self.episodes, "peak_unwanted_hz": round(self.peak_hz),
                "flooding_at_end": self.flooding}
