"""Micro-benchmark of the telemetry hot path, for `hsv bench`.

`run_telemetry_benchmark()` runs a dummy 1 kHz control loop (sleep-until-deadline pacing, a
few dozen small numpy operations per step, like a controller) in segments with the recorder
off and on (recording to a temporary .rrd with the drain thread running), and reports:

  push_median_ns / push_p99_ns / push_max_ns - cost of one TelemetryRecorder.push() call
      inside the paced loop (decimator + ring copy), timed one by one with perf_counter_ns;
      noop_call_median_ns / _p99_ns - the same call site timed with a no-op function in the
      "off" segments: the floor set by this machine (cold caches after every sleep);
      push_hot_median_ns / _p99_ns - back-to-back pushes of kept rows, warm caches;
      timer_overhead_ns - cost of the timing itself (included in all of the above);
  compute_off_us_* / compute_on_us_* - compute time per loop step (median, p99), telemetry
      push included when on;
  telemetry_overhead_pct - 100 * (mean compute on - mean compute off) / mean compute off
      (includes the rare steps stretched by drain-thread GIL contention);
  telemetry_overhead_median_pct - the same with medians (the typical step);
  lateness_off_us_p99 / lateness_on_us_p99 - how late the loop woke up after its deadline
      (where drain-thread GIL contention would show);
  rows_sent, rows_dropped, rrd_bytes of the "on" segments.

Figures are wall-clock measurements on a shared machine: compare on vs off from one run.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from fcs.telemetry.recorder import TelemetryRecorder
from fcs.telemetry.schema import Channel, TelemetrySchema
from fcs.telemetry.sink import SinkConfig


def bench_schema(n_channels: int = 48) -> TelemetrySchema:
    """A synthetic schema of n_channels scalar channels under /bench/."""
    return TelemetrySchema([Channel(f"/bench/ch{k:02d}", f"ch{k:02d}",
                                    (50 + 4 * k % 200, 120, 200), "u")
                            for k in range(n_channels)])


class _DummyController:
    """Stand-in for a control step: small numpy ops with out= and scalar arithmetic."""

    def __init__(self, n: int = 8) -> None:
        self.x = np.linspace(0.1, 1.0, n)
        self.w = np.full((n, n), 0.01)
        self.tmp = np.zeros(n)
        self.tmp2 = np.zeros(n)

    def step(self, u: float) -> float:
        x, tmp, tmp2 = self.x, self.tmp, self.tmp2
        acc = 0.0
        for _ in range(6):
            np.dot(self.w, x, out=tmp)
            np.tanh(tmp, out=tmp2)
            np.multiply(tmp2, 0.5, out=tmp)
            np.add(x, tmp, out=x)
            np.multiply(x, 0.9, out=x)
            acc += float(x[0]) * u
        return acc


def _timer_overhead_ns(n: int = 20000) -> float:
    clock = time.perf_counter_ns
    samples = np.empty(n, dtype=np.int64)
    for i in range(n):
        t0 = clock()
        samples[i] = clock() - t0
    return float(np.median(samples))


def _noop_push(t_sim_ns: int, t_wall_ns: int, values) -> bool:
    return False


def _run_segment(n_steps: int, period_ns: int, recorder: TelemetryRecorder | None,
                 compute_ns: np.ndarray, late_ns: np.ndarray, push_ns: np.ndarray,
                 t_sim_start_ns: int, n_channels: int) -> None:
    """Paced loop; push_ns gets the push cost (or, recorder off, a no-op call's cost)."""
    clock = time.perf_counter_ns
    ctrl = _DummyController()
    row = np.zeros(n_channels)
    deadline = clock() + period_ns
    for i in range(n_steps):
        while True:  # sleep-until-deadline pacing with a short final spin
            now = clock()
            remaining = deadline - now
            if remaining <= 0:
                break
            if remaining > 300_000:
                time.sleep((remaining - 200_000) * 1e-9)
        late_ns[i] = now - deadline
        t0 = clock()
        y = ctrl.step(1.0)
        row[0] = y
        t_sim = t_sim_start_ns + i * period_ns
        if recorder is not None:
            p0 = clock()
            recorder.push(t_sim, time.time_ns(), row)
            push_ns[i] = clock() - p0
        else:
            p0 = clock()
            _noop_push(t_sim, time.time_ns(), row)
            push_ns[i] = clock() - p0
        compute_ns[i] = clock() - t0
        deadline += period_ns


def _hot_push_ns(schema: TelemetrySchema, n: int = 20000) -> tuple[float, float]:
    """(median, p99) ns of back-to-back pushes of kept rows (warm caches, no pacing)."""
    rec = TelemetryRecorder("hsv-bench", "hot", schema, telemetry_rate_hz=1e9)
    rec._enabled = True  # no sinks and no drain thread: the ring is drained by hand below
    ring = rec._ring
    out_v = np.zeros((ring.capacity, 1 + len(schema)))
    out_s = np.zeros(ring.capacity, np.int64)
    out_w = np.zeros(ring.capacity, np.int64)
    row = schema.new_row()
    samples = np.empty(n, np.int64)
    clock = time.perf_counter_ns
    for i in range(n):
        if ring.pending() >= ring.capacity - 1:
            ring.drain(out_v, out_s, out_w)
        t0 = clock()
        rec.push(i, i, row)
        samples[i] = clock() - t0
    return float(np.median(samples)), float(np.percentile(samples, 99))


def run_telemetry_benchmark(duration_s: float = 4.0, loop_rate_hz: float = 1000.0,
                            telemetry_rate_hz: float = 100.0, n_channels: int = 48,
                            segments: int = 4, workdir: str | Path | None = None) -> dict:
    """Run the on/off benchmark (see module docstring) and return its figures."""
    if duration_s <= 0 or loop_rate_hz <= 0 or segments < 2:
        raise ValueError("need duration_s > 0, loop_rate_hz > 0 and segments >= 2")
    period_ns = round(1e9 / loop_rate_hz)
    steps = max(10, int(duration_s * loop_rate_hz / segments))
    schema = bench_schema(n_channels)
    off_compute, off_late, on_compute, on_late, pushes, noops = [], [], [], [], [], []
    rows_sent = rows_dropped = rrd_bytes = 0
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for seg in range(segments):
            compute = np.zeros(steps, np.int64)
            late = np.zeros(steps, np.int64)
            push = np.zeros(steps, np.int64)
            if seg % 2 == 0:
                _run_segment(steps, period_ns, None, compute, late, push, 0, n_channels)
                off_compute.append(compute)
                off_late.append(late)
                noops.append(push)
                continue
            rrd = Path(tmp) / f"bench{seg}.rrd"
            rec = TelemetryRecorder("hsv-bench", f"bench-{seg}", schema, SinkConfig(rrd_path=rrd),
                                    telemetry_rate_hz=telemetry_rate_hz).start()
            try:
                _run_segment(steps, period_ns, rec, compute, late, push, seg * steps * period_ns,
                             n_channels)
            finally:
                summary = rec.close()
            rows_sent += summary["rows_sent"]
            rows_dropped += summary["rows_dropped"]
            rrd_bytes += rrd.stat().st_size
            on_compute.append(compute)
            on_late.append(late)
            pushes.append(push)
    off_c = np.concatenate(off_compute) / 1e3
    on_c = np.concatenate(on_compute) / 1e3
    push_all = np.concatenate(pushes)
    noop_all = np.concatenate(noops)
    hot = _hot_push_ns(schema)
    return {
        "loop_rate_hz": loop_rate_hz,
        "telemetry_rate_hz": telemetry_rate_hz,
        "n_channels": n_channels,
        "steps_per_mode": int(off_c.shape[0]),
        "push_median_ns": float(np.median(push_all)),
        "push_p99_ns": float(np.percentile(push_all, 99)),
        "push_max_ns": float(push_all.max()),
        "noop_call_median_ns": float(np.median(noop_all)),
        "noop_call_p99_ns": float(np.percentile(noop_all, 99)),
        "push_hot_median_ns": hot[0],
        "push_hot_p99_ns": hot[1],
        "timer_overhead_ns": _timer_overhead_ns(),
        "compute_off_us_median": float(np.median(off_c)),
        "compute_off_us_p99": float(np.percentile(off_c, 99)),
        "compute_on_us_median": float(np.median(on_c)),
        "compute_on_us_p99": float(np.percentile(on_c, 99)),
        "telemetry_overhead_pct": float(100.0 * (on_c.mean() - off_c.mean()) / off_c.mean()),
        "telemetry_overhead_median_pct": float(
            100.0 * (np.median(on_c) - np.median(off_c)) / np.median(off_c)),
        "lateness_off_us_p99": float(np.percentile(np.concatenate(off_late), 99) / 1e3),
        "lateness_on_us_p99": float(np.percentile(np.concatenate(on_late), 99) / 1e3),
        "rows_sent": rows_sent,
        "rows_dropped": rows_dropped,
        "rrd_bytes": rrd_bytes,
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run_telemetry_benchmark(), indent=2))
