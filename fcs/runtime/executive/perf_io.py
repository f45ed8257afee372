"""Save and load perf counters and histograms (npz), so another process can build the report.

The `fcs` process saves its executive's counters at exit (`fcs_perf.npz`), the plant its
latency histogram (`plant_latency.npz`); `hsv timing` loads both and writes timing.json and the
PNG with fcs.runtime.executive.report. Off the hot path.
"""
from __future__ import annotations

import json
import os

import numpy as np

from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.runtime.executive.perf import PerfCounters
from fcs.runtime.executive.schedule import TaskSpec, validate_schedule
from fcs.runtime.process.files import save_npz


def _hist_arrays(prefix: str, h: LatencyHistogram) -> dict:
    return {f"{prefix}.counts": h.counts, f"{prefix}.stats": h.stats,
            f"{prefix}.shape": np.array([h.n_bins, h.bin_ns, h.lo_ns], dtype=np.int64)}


def _hist_from(z, prefix: str) -> LatencyHistogram:
    n_bins, bin_ns, lo_ns = (int(v) for v in z[f"{prefix}.shape"])
    h = LatencyHistogram(n_bins, bin_ns, lo_ns)
    h.counts[:] = z[f"{prefix}.counts"]
    h.stats[:] = z[f"{prefix}.stats"]
    return h


def save_histogram(path: str | os.PathLike, h: LatencyHistogram) -> None:
    save_npz(path, _hist_arrays("h", h))


def load_histogram(path: str | os.PathLike) -> LatencyHistogram:
    with np.load(path) as z:
        return _hist_from(z, "h")


def save_perf(path: str | os.PathLike, perf: PerfCounters, tasks: list[TaskSpec]) -> None:
    table = [{"name": t.name, "rate_hz": t.rate_hz, "offset": t.offset, "budget_us": t.budget_us}
             for t in tasks]
    arrays = {"table": np.frombuffer(json.dumps({"base_rate_hz": perf.info.base_rate_hz,
                                                 "tasks": table}).encode(), dtype=np.uint8),
              "counters": perf.counters, "task_runs": perf.task_runs,
              "task_overruns": perf.task_overruns, "task_faults": perf.task_faults,
              "overruns_per_s": perf.overruns_per_s, "slips_per_s": perf.slips_per_s,
              "started": np.array([int(perf._started)])}
    arrays.update(_hist_arrays("period_error", perf.period_error))
    arrays.update(_hist_arrays("cycle_compute", perf.cycle_compute))
    arrays.update(_hist_arrays("cycle_interval", perf.cycle_interval))
    for i in range(len(tasks)):
        arrays.update(_hist_arrays(f"task{i}.compute", perf.task_compute[i]))
        arrays.update(_hist_arrays(f"task{i}.interval", perf.task_interval[i]))
    save_npz(path, arrays)


def load_perf(path: str | os.PathLike) -> PerfCounters:
    """A PerfCounters with the saved state (for timing_report / write_timing_png)."""
    with np.load(path) as z:
        meta = json.loads(bytes(z["table"]).decode())
        tasks = [TaskSpec(**t) for t in meta["tasks"]]
        info = validate_schedule(meta["base_rate_hz"], tasks)
        perf = PerfCounters(tasks, info, max_seconds=len(z["overruns_per_s"]))
        for name in ("counters", "task_runs", "task_overruns", "task_faults", "overruns_per_s",
                     "slips_per_s"):
            getattr(perf, name)[:] = z[name]
        perf._started = bool(z["started"][0])
        for attr in ("period_error", "cycle_compute", "cycle_interval"):
            src = _hist_from(z, attr)
            getattr(perf, attr).counts[:] = src.counts
            getattr(perf, attr).stats[:] = src.stats
        for i in range(len(tasks)):
            for kind, target in (("compute", perf.task_compute[i]), ("interval", perf.task_interval[i])):
                src = _hist_from(z, f"task{i}.{kind}")
                target.counts[:] = src.counts
                target.stats[:] = src.stats
    return perf
