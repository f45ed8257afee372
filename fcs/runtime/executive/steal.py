"""CPU time the host stole from this virtual machine: the `steal` column of /proc/stat.

A VM's vCPU can be runnable and still not run, because the hypervisor gave the physical CPU to
someone else. The guest sees it as stolen time, and nothing inside the guest can prevent it: a loop
that slips while steal is high was starved, not slow. `StealMeter` reads the "cpu" line of /proc/stat
at the start and at the end of a run and reports the share of all CPU time that was stolen between
the two (0.0 when the kernel does not report steal). Off the hot path: one small file read each.
"""
from __future__ import annotations

import os
import time

_STAT = "/proc/stat"
_STEAL = 7   # user nice system idle iowait irq softirq steal guest guest_nice (fields after "cpu")


def read_cpu_ticks() -> tuple[int, int] | None:
    """(all CPU time, stolen time) of all CPUs, in clock ticks since boot; None if unavailable."""
    try:
        with open(_STAT, "rb") as fh:
            line = fh.readline().split()
    except OSError:
        return None
    if not line or line[0] != b"cpu":
        return None
    values = [int(v) for v in line[1:9]]   # guest time is already counted in user time
    if len(values) <= _STEAL:
        values += [0] * (_STEAL + 1 - len(values))
    return sum(values), values[_STEAL]


class StealMeter:
    """start() then stop(): the stolen share of the CPU time in between."""

    def __init__(self) -> None:
        self._t0 = None
        self._wall0 = 0.0
        self.result: dict | None = None

    def start(self) -> "StealMeter":
        self._t0 = read_cpu_ticks()
        self._wall0 = time.monotonic()
        return self

    def stop(self) -> dict:
        """{steal_pct: % of all CPU time stolen, steal_cpu_s: CPU-seconds stolen, window_s, available}."""
        t1 = read_cpu_ticks()
        wall = time.monotonic() - self._wall0
        if self._t0 is None or t1 is None:
            self.result = {"steal_pct": None, "steal_cpu_s": None, "window_s": round(wall, 3), "available": False}
            return self.result
        total, stolen = t1[0] - self._t0[0], t1[1] - self._t0[1]
        hz = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        self.result = {"steal_pct": round(100.0 * stolen / total, 2) if total > 0 else 0.0,
                       "steal_cpu_s": round(stolen / hz, 3), "window_s": round(wall, 3), "available": True}
        return self.result


def format_steal(result: dict | None) -> str:
    """`steal 0.4 % (0.5 CPU-s of 120 s)` or `steal not reported`."""
    if not result or result.get("steal_pct") is None:
        return "steal not reported"
    return f"steal {result['steal_pct']:.1f} % ({result['steal_cpu_s']:g} CPU-s in {result['window_s']:g} s)"
