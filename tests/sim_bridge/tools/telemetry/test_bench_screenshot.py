"""The benchmark the lead calls from `hsv bench`, and the headless dashboard screenshot."""
import struct

import numpy as np
import pytest

from sim_bridge.tools.bench.telemetry import run_telemetry_benchmark
from sim_bridge.tools.telemetry.readback import read_rrd
from sim_bridge.tools.telemetry.screenshot import ScreenshotUnavailable, render_screenshot, vulkan_drivers
from synthetic_telemetry import run_synthetic

KEYS = ("push_median_ns", "push_p99_ns", "push_hot_median_ns", "noop_call_median_ns",
        "compute_off_us_median", "compute_on_us_median", "telemetry_overhead_pct",
        "lateness_on_us_p99")


@pytest.mark.process
def test_benchmark_reports_every_figure_from_a_real_recording():
    result = run_telemetry_benchmark(duration_s=0.8, segments=2, n_channels=8)
    for key in KEYS:
        assert key in result and result[key] == result[key], key  # present and not NaN
    assert result["push_median_ns"] > 0 and result["compute_on_us_median"] > 0
    assert result["steps_per_mode"] == 400
    assert result["rows_sent"] == 40 and result["rows_dropped"] == 0  # 0.4 s at 100 Hz
    assert result["rrd_bytes"] > 0
    with pytest.raises(ValueError):
        run_telemetry_benchmark(duration_s=0)


def test_readback_of_a_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such .rrd"):
        read_rrd(tmp_path / "nope.rrd")


@pytest.mark.slow
@pytest.mark.process
def test_render_screenshot_of_a_recorded_dashboard(tmp_path):
    rrd, png = tmp_path / "run.rrd", tmp_path / "dash.png"
    run_synthetic(str(rrd), "fcs", 2.0, app_id="hsv-hil-test", recording_id="rid-shot",
                  realtime=False)
    with pytest.raises(FileNotFoundError):
        render_screenshot(tmp_path / "missing.rrd", png)
    try:
        render_screenshot(rrd, png)
    except ScreenshotUnavailable as exc:
        if vulkan_drivers():  # a driver is there: failing to render is a defect, not a missing package
            raise
        assert "mesa-vulkan-drivers" in str(exc)
        pytest.skip(f"no Vulkan driver on this machine (apt-get install mesa-vulkan-drivers): {exc}")
    header = png.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", header[16:24])
    assert (width, height) == (1920, 1080)
    # Plotted lines: many pixels in the synthetic channels' colours (legend dots alone: ~50).
    from PIL import Image

    pixels = np.asarray(Image.open(png).convert("RGB")).astype(int)
    coloured = sum(int((np.abs(pixels - np.array(c)).sum(axis=2) < 30).sum())
                   for c in [(230, 70, 70), (80, 200, 120), (90, 140, 255), (255, 165, 60)])
    assert coloured > 1500, coloured
