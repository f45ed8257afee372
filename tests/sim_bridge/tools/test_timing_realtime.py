"""HIL-style timing test in the suite: both processes in real time at 1 kHz for about 5 s.

Asserts only what holds on a noisy 2-core machine; the strict figures (period error, compute and
latency p99, slips) live in `hsv timing` and the README. Prints the full table.
"""
import json

import pytest

from hsv_harness import hsv

pytestmark = pytest.mark.process


@pytest.mark.realtime
def test_five_seconds_real_time_at_1_khz_every_cycle_accounted_for(tmp_path):
    r = hsv("timing", "--duration", "5", "--floor-seconds", "1", "--telemetry", "off", "--out", str(tmp_path),
            timeout=180)
    print(r.stdout)
    t = json.loads((tmp_path / "timing.json").read_text())
    plant = json.loads((tmp_path / "plant_summary.json").read_text())
    assert t["rate_hz"] == 1000
    # every cycle accounted for: cycles = ticks run + ticks skipped
    assert t["cycles"] == t["cycles_run"] + t["ticks_skipped"]
    achieved_fcs = t["cycles_run"] / t["duration_s"]
    assert abs(achieved_fcs - 1000) <= 20, achieved_fcs
    assert abs(plant["achieved_rate_hz"] - 1000) <= 20, plant["achieved_rate_hz"]
    assert t["overruns"] < 0.05 * t["cycles_run"]
    assert t["latency_us"]["count"] >= 0.95 * plant["steps"]
    for key in ("period_error_us", "compute_us", "latency_us", "floor_period_error_us"):
        assert t[key]["p99"] is not None and t[key]["p50"] <= t[key]["p99"] <= t[key]["max"]
    assert (tmp_path / "timing.png").stat().st_size > 10_000
