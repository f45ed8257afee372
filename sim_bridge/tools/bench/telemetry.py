"""Micro-benchmark of the telemetry hot path, for `hsv bench`.

`run_telemetry_benchmark()` runs a dummy 1 kHz control loop (sleep-until-deadline pacing, a
few dozen small numpy operations per step, like a controller) in short segments alternating
telemetry off and on. One recorder (recording to a temporary .rrd, its drain process running)
lives through all segments; "off" segments call a no-op at the push site, so its drain process
has nothing to do then (it sleeps in select()). Alternating short segments cancels the slow
load drift of a shared machine. Reported:

  push_median_ns / push_p99_ns / push_max_ns - cost of one TelemetryRecorder.push() call
      inside the paced loop (decimator + ring copy), timed one by one with perf_counter_ns;
      noop_call_median_ns / _p99_ns - the same call site timed with a no-op function in the
      "off" segments: the floor set by this machine (cold caches after every sleep);
      push_hot_median_ns / _p99_ns - back-to-back pushes of kept rows, warm caches;
      timer_overhead_ns - cost of the timing itself (included in all of the above);
  compute_off_us_* / compute_on_us_* - step time (compute per loop step: median, p99),
      telemetry push included when on;
  telemetry_overhead_pct - 100 * (median step on - median step off) / median step off (the
      typical step; = telemetry_overhead_median_pct); telemetry_overhead_p99_pct and
      telemetry_overhead_mean_pct - the same from p99s and means (rare stretched steps);
  lateness_off_us_p99 / lateness_on_us_p99 - how late the loop woke up after its deadline;
  drain_cpu_s - CPU time of the drain process (start-up imports included);
  control_process_other_threads_cpu_s - CPU time of every thread of THIS process but the main
      one during the segments (Linux; where an in-process drain thread would show);
  rows_sent, rows_dropped, rrd_bytes, problems of the recorder.

Figures are wall-clock measurements on a shared machine: compare on vs off from one run.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from fcs.runtime.telemetry.recorder import TelemetryRecorder
from fcs.runtime.telemetry.schema import Channel, TelemetrySchema
from fcs.runtime.telemetry.sink import SinkConfig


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
    rec._enabled = True  # no sinks and no drain process: the ring is drained by hand below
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


def _other_threads_cpu_s() -> float | None:
    """CPU time [s] of every thread of this process except the main one (Linux /proc)."""
    main = threading.main_thread().native_id
    total = 0
    try:
        for tid in os.listdir("/proc/self/task"):
            if int(tid) == main:
                continue
            try:
                with open(f"/proc/self/task/{tid}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except FileNotFoundError:
                continue  # the thread ended meanwhile
            total += int(fields[11]) + int(fields[12])  # utime, stime [clock ticks]
    except (OSError, ValueError, IndexError):
        return None
    return total / os.sysconf("SC_CLK_TCK")


def _pct(on: float, off: float) -> float:
    return float(100.0 * (on - off) / off) if off > 0 else float("nan")


def _alternating_segments(rec: TelemetryRecorder, segments: int, steps: int, period_ns: int,
                          n_channels: int) -> dict[str, np.ndarray]:
    """Run `segments` paced segments of `steps`, telemetry off (even) and on (odd).

    Per-step samples [ns], all segments of a mode joined: compute_off / compute_on (step
    time), late_off / late_on (wake-up lateness), call_off (the no-op call) / call_on (push).
    """
    parts: dict[str, list[np.ndarray]] = {f"{what}_{mode}": [] for what in ("compute", "late", "call")
                                          for mode in ("off", "on")}
    for seg in range(segments):
        on = seg % 2 == 1
        compute, late, call = (np.zeros(steps, np.int64) for _ in range(3))
        _run_segment(steps, period_ns, rec if on else None, compute, late, call,
                     seg * steps * period_ns, n_channels)
        mode = "on" if on else "off"
        parts[f"compute_{mode}"].append(compute)
        parts[f"late_{mode}"].append(late)
        parts[f"call_{mode}"].append(call)
    return {key: np.concatenate(arrays) for key, arrays in parts.items()}


def _figures(samples: dict[str, np.ndarray], hot: tuple[float, float]) -> dict:
    """The cost and overhead figures of the module docstring from the segments' samples."""
    off_c, on_c = samples["compute_off"] / 1e3, samples["compute_on"] / 1e3
    push, noop = samples["call_on"], samples["call_off"]
    off_med, on_med = float(np.median(off_c)), float(np.median(on_c))
    off_p99, on_p99 = float(np.percentile(off_c, 99)), float(np.percentile(on_c, 99))
    return {
        "steps_per_mode": int(off_c.shape[0]),
        "push_median_ns": float(np.median(push)),
        "push_p99_ns": float(np.percentile(push, 99)),
        "push_max_ns": float(push.max()),
        "noop_call_median_ns": float(np.median(noop)),
        "noop_call_p99_ns": float(np.percentile(noop, 99)),
        "push_hot_median_ns": hot[0],
        "push_hot_p99_ns": hot[1],
        "timer_overhead_ns": _timer_overhead_ns(),
        "compute_off_us_median": off_med,
        "compute_off_us_p99": off_p99,
        "compute_on_us_median": on_med,
        "compute_on_us_p99": on_p99,
        "telemetry_overhead_pct": _pct(on_med, off_med),
        "telemetry_overhead_median_pct": _pct(on_med, off_med),
        "telemetry_overhead_p99_pct": _pct(on_p99, off_p99),
        "telemetry_overhead_mean_pct": _pct(float(on_c.mean()), float(off_c.mean())),
        "lateness_off_us_p99": float(np.percentile(samples["late_off"], 99) / 1e3),
        "lateness_on_us_p99": float(np.percentile(samples["late_on"], 99) / 1e3),
    }


def run_telemetry_benchmark(duration_s: float = 4.0, loop_rate_hz: float = 1000.0,
                            telemetry_rate_hz: float = 100.0, n_channels: int = 48,
                            segments: int = 20, workdir: str | Path | None = None) -> dict:
    """Run the on/off benchmark (see module docstring) and return its figures.

    duration_s of loop time in total, split into `segments` alternating off/on segments.
    telemetry_rate_hz = loop_rate_hz gives a busy drain (every step sent).
    """
    if duration_s <= 0 or loop_rate_hz <= 0 or segments < 2:
        raise ValueError("need duration_s > 0, loop_rate_hz > 0 and segments >= 2")
    period_ns = round(1e9 / loop_rate_hz)
    steps = max(10, int(duration_s * loop_rate_hz / segments))
    schema = bench_schema(n_channels)
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        rrd = Path(tmp) / "bench.rrd"
        rec = TelemetryRecorder("hsv-bench", "bench", schema, SinkConfig(rrd_path=rrd),
                                telemetry_rate_hz=telemetry_rate_hz).start()
        try:
            threads_cpu0 = _other_threads_cpu_s()
            samples = _alternating_segments(rec, segments, steps, period_ns, n_channels)
            threads_cpu1 = _other_threads_cpu_s()
        finally:
            summary = rec.close()
        rrd_bytes = rrd.stat().st_size if rrd.exists() else 0
    other_cpu = (None if threads_cpu0 is None or threads_cpu1 is None
                 else threads_cpu1 - threads_cpu0)
    return {
        "loop_rate_hz": loop_rate_hz,
        "telemetry_rate_hz": telemetry_rate_hz,
        "n_channels": n_channels,
        **_figures(samples, _hot_push_ns(schema)),
        "rows_sent": summary["rows_sent"],
        "rows_dropped": summary["rows_dropped"],
        "rrd_bytes": rrd_bytes,
        "drain_cpu_s": summary["drain_cpu_s"],
        "control_process_other_threads_cpu_s": other_cpu,
        "problems": summary["problems"],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="telemetry hot-path benchmark (on vs off)")
    ap.add_argument("--duration-s", type=float, default=4.0)
    ap.add_argument("--telemetry-rate-hz", type=float, default=100.0)
    ap.add_argument("--channels", type=int, default=48)
    ap.add_argument("--segments", type=int, default=20)
    a = ap.parse_args(argv)
    print(json.dumps(run_telemetry_benchmark(a.duration_s, telemetry_rate_hz=a.telemetry_rate_hz,
                                             n_channels=a.channels, segments=a.segments),
                     indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
