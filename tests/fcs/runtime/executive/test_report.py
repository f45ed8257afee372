"""timing.json dict, text table and PNG from a fake-clock run with a stall and latencies."""
import json

from fcs.runtime.executive.clock import FakeClock
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.floor import measure_spin_floor
from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.runtime.executive.report import (format_timing_table, timing_report, write_timing_json,
                                  write_timing_png)
from fcs.runtime.executive.schedule import TaskSpec
from fcs.runtime.executive.ticker import Ticker

P = 1_000_000
REQUIRED = ["rate_hz", "duration_s", "cycles", "period_error_us", "compute_us", "latency_us",
            "overruns", "slips", "late_commands", "floor_period_error_us", "tasks"]


def run_fake():
    c = FakeClock()

    def ctrl(tick, now_ns):
        c.advance(3 * P + P // 2 if tick == 1500 else 40_000)

    def tlm(tick, now_ns):
        c.advance(120_000 if tick == 2003 else 30_000)   # one overrun (budget 100 us)

    ex = Executive(1000, [TaskSpec("ctrl", 1000, 0, 400), TaskSpec("tlm", 10, 3, 100)],
                   {"ctrl": ctrl, "tlm": tlm}, c, Ticker(P, c))
    ex.run(n_cycles=2500)
    lat = LatencyHistogram(4000, 1000)
    for k in range(1000):
        lat.record(200_000 + 100 * k)   # 200..300 us
    return ex, lat


def test_timing_report_has_the_keys_and_exact_counts(tmp_path):
    ex, lat = run_fake()
    floor = measure_spin_floor(1000, 0.05, clock=FakeClock())
    rep = timing_report(ex, latency=lat, floor=floor, late_commands=2)
    for k in REQUIRED:
        assert k in rep, k
    for k in ["period_error_us", "compute_us", "latency_us", "floor_period_error_us"]:
        assert {"p50", "p99", "max"} <= set(rep[k])
    assert rep["rate_hz"] == 1000
    assert rep["cycles"] == 2503 and rep["cycles_run"] == 2500 and rep["ticks_skipped"] == 3
    assert rep["slips"] == 1 and rep["overruns"] == 2 and rep["cycle_overruns"] == 1
    assert rep["late_commands"] == 2
    assert rep["compute_us"]["max"] == 3500.0 and rep["compute_us"]["p50"] == 41.0
    assert rep["latency_us"]["p50"] == 250.0 and rep["latency_us"]["max"] == 299.9
    assert rep["duration_s"] == 2.503
    # tlm is due on 3, 103, ..., 2403; tick 1503 fell in the stall and was skipped: it ran on the first
    # tick after (its 25 runs are all there)
    assert rep["tasks"]["tlm"]["overruns"] == 1 and rep["tasks"]["tlm"]["runs"] == 25
    assert rep["jitter_ratio_p99"] is None           # fake floor is zero: no ratio
    path = write_timing_json(tmp_path / "out" / "timing.json", rep)
    assert json.loads(path.read_text()) == rep


def test_table_fits_one_screen_and_png_is_written(tmp_path):
    ex, lat = run_fake()
    rep = timing_report(ex, latency=lat)
    table = format_timing_table(rep)
    lines = table.splitlines()
    assert len(lines) <= 24 and max(len(line) for line in lines) <= 100
    assert "period error" in table and "ctrl" in table and "slips 1" in table
    png = write_timing_png(tmp_path / "timing.png", ex, latency=lat)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    import matplotlib.image as mpimg
    img = mpimg.imread(png)
    assert img.shape[:2] == (700, 1100)
    print("\n" + table)
