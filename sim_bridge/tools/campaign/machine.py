"""How busy the machine was while a campaign ran (Linux /proc/stat), to tell a quiet measurement
from one shared with other work: busy cores over an interval, minus what the campaign itself used
(its runs' CPU time as the workers measured it, plus this process's), is the load of everything else.
"""
from __future__ import annotations

import os
import time


def cpu_jiffies() -> tuple[int, int] | None:
    """(busy, total) jiffies of all CPUs since boot; None where /proc/stat does not exist."""
    try:
        with open("/proc/stat") as fh:
            fields = [int(x) for x in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)   # idle + iowait
    return sum(fields) - idle, sum(fields)


class LoadMeter:
    """Busy cores of the whole machine between start() and stop()."""

    def start(self) -> None:
        self.t0 = time.monotonic()
        self.j0 = cpu_jiffies()
        self.cpu0 = time.process_time()

    def stop(self) -> dict:
        dt = time.monotonic() - self.t0
        j1 = cpu_jiffies()
        out = {"interval_s": round(dt, 3), "driver_cpu_s": round(time.process_time() - self.cpu0, 3),
               "loadavg_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
               "machine_busy_cores": None}
        if self.j0 is not None and j1 is not None and j1[1] > self.j0[1]:
            ncpu = os.cpu_count() or 1
            out["machine_busy_cores"] = round((j1[0] - self.j0[0]) / (j1[1] - self.j0[1]) * ncpu, 3)
        return out
