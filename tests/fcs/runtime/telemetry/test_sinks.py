"""Live sinks: unreachable/dying viewers never block the pushing thread; serve; no display."""
import argparse
import logging
import socket
import subprocess
import time

import numpy as np
import pytest

from sim_bridge.tools.telemetry.readback import read_rrd
from fcs.runtime.telemetry.recorder import TelemetryRecorder
from fcs.runtime.telemetry.schema import TelemetrySchema
from sim_bridge.tools.telemetry.screenshot import ScreenshotUnavailable, headless_viewer, wait_for_recording
from fcs.runtime.telemetry.sink import (SinkConfig, add_sink_arguments, bundled_rerun_executable,
                                sink_config_from_args, tcp_reachable)

pytestmark = pytest.mark.process  # the recorder's drain is a process of its own

APP = "hsv-hil-test"
SCHEMA = TelemetrySchema.from_tuples([("/test/a", "a", (255, 0, 0), "ft"),
                                      ("/test/b", "b", (0, 255, 0), "deg")])


def closed_port():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]  # nobody listens once the socket is closed


def paced_pushes(rec, n, start=0, period_s=0.001):
    """Push n rows at ~1 kHz of wall time; returns the cost of each push() [ns]."""
    row = SCHEMA.new_row()
    cost = np.zeros(n, np.int64)
    for i in range(n):
        row[0] = start + i
        row[1] = -(start + i)
        t0 = time.perf_counter_ns()
        rec.push((start + i) * 1_000_000, time.time_ns(), row)
        cost[i] = time.perf_counter_ns() - t0
        time.sleep(period_s)
    return cost


@pytest.mark.realtime
def test_unreachable_connect_url_never_blocks_and_is_reported_once(tmp_path, caplog):
    rrd = tmp_path / "run.rrd"
    url = f"rerun+http://127.0.0.1:{closed_port()}/proxy"
    caplog.set_level(logging.WARNING, logger="fcs.runtime.telemetry")
    t0 = time.monotonic()
    rec = TelemetryRecorder(APP, "rid-unreachable", SCHEMA,
                            SinkConfig(rrd_path=rrd, connect_url=url),
                            telemetry_rate_hz=1000.0).start()
    start_s = time.monotonic() - t0
    cost = paced_pushes(rec, 1000)
    t0 = time.monotonic()
    summary = rec.close()
    close_s = time.monotonic() - t0

    # rerun alone blocks ~5 s in set_sinks and again in disconnect for such a URL.
    assert start_s < 3.0 and close_s < 3.0, (start_s, close_s)
    assert np.median(cost) < 100_000 and cost.max() < 100_000_000, (np.median(cost), cost.max())
    assert summary["sinks"] == [f"file:{rrd}"]
    assert len(summary["problems"]) == 1 and "not reachable" in summary["problems"][0]
    assert url in summary["problems"][0]
    assert sum("not reachable" in r.getMessage() for r in caplog.records) == 1
    data = read_rrd(rrd)
    assert data.rows("/test/a") == 1000 and summary["rows_dropped"] == 0
    np.testing.assert_array_equal(data.entities["/test/b"].values, -np.arange(1000.0))


@pytest.mark.realtime
def test_viewer_dying_mid_run_does_not_disturb_the_run(tmp_path):
    exe = bundled_rerun_executable()
    assert exe, "rerun-sdk ships the rerun binary"
    port = closed_port()
    server = subprocess.Popen([exe, "--serve-grpc", "--port", str(port)],
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 20
        while tcp_reachable("127.0.0.1", port) is not None:
            assert time.monotonic() < deadline and server.poll() is None, "server did not start"
            time.sleep(0.1)
        rrd = tmp_path / "run.rrd"
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        rec = TelemetryRecorder(APP, "rid-dying", SCHEMA, SinkConfig(rrd_path=rrd, connect_url=url),
                                telemetry_rate_hz=1000.0).start()
        assert rec.summary()["sinks"] == [f"file:{rrd}", f"connect:{url}"]
        cost = paced_pushes(rec, 500)
        server.kill()
        server.wait(timeout=10)
        cost = np.concatenate([cost, paced_pushes(rec, 500, start=500)])
        t0 = time.monotonic()
        summary = rec.close()
        assert time.monotonic() - t0 < 8.0
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
    assert np.median(cost) < 100_000 and cost.max() < 100_000_000
    assert summary["rows_sent"] == 1000 and summary["rows_dropped"] == 0
    assert read_rrd(rrd).rows("/test/a") == 1000


def test_serve_port_in_use_is_reported_and_the_file_is_complete(tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        rrd = tmp_path / "run.rrd"
        rec = TelemetryRecorder(APP, "rid-busy", SCHEMA, SinkConfig(rrd_path=rrd, serve_port=port),
                                telemetry_rate_hz=1000.0).start()
        paced_pushes(rec, 100, period_s=0)
        summary = rec.close()
    assert summary["serve_uri"] is None
    assert len(summary["problems"]) == 1 and f"127.0.0.1:{port}" in summary["problems"][0]
    assert read_rrd(rrd).rows("/test/a") == 100


def test_viewer_request_without_display_says_so_and_records_anyway(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rrd = tmp_path / "run.rrd"
    rec = TelemetryRecorder(APP, "rid-nodisplay", SCHEMA,
                            SinkConfig(rrd_path=rrd, viewer=True, viewer_port=closed_port()),
                            telemetry_rate_hz=1000.0).start()
    paced_pushes(rec, 50, period_s=0)
    summary = rec.close()
    assert rec.viewer_pid is None
    assert len(summary["problems"]) == 1
    assert "no display" in summary["problems"][0] and "DISPLAY" in summary["problems"][0]
    assert read_rrd(rrd).rows("/test/b") == 50


def test_only_live_sinks_all_failing_disables_telemetry_cleanly():
    rec = TelemetryRecorder(APP, "rid-none", SCHEMA,
                            SinkConfig(connect_url=f"rerun+http://127.0.0.1:{closed_port()}/proxy"))
    rec.start()
    assert not rec.enabled and not rec.push(0, 0, SCHEMA.new_row())
    summary = rec.close()
    assert summary["enabled"] is False
    assert any("telemetry disabled" in p for p in summary["problems"])


@pytest.mark.slow
def test_serve_lets_a_viewer_attach_late_without_losing_data(tmp_path):
    port = closed_port()
    rrd = tmp_path / "run.rrd"
    rec = TelemetryRecorder(APP, "rid-serve", SCHEMA,
                            SinkConfig(rrd_path=rrd, serve_port=port, serve_memory_limit="64MiB"),
                            telemetry_rate_hz=1000.0).start()
    try:
        assert rec.serve_uri == f"rerun+http://127.0.0.1:{port}/proxy"
        assert tcp_reachable("127.0.0.1", port) is None
        paced_pushes(rec, 600, period_s=0)
        deadline = time.monotonic() + 30.0   # all 600 rows are out of the ring before any viewer exists
        while rec.summary()["rows_sent"] < 600 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert rec.summary()["rows_sent"] == 600
        try:
            with headless_viewer() as viewer:  # the late viewer
                viewer.open(rec.serve_uri)
                timeline = wait_for_recording(viewer, timeout_s=30)
                deadline = time.monotonic() + 20
                while timeline.end < 599_000_000 and time.monotonic() < deadline:
                    time.sleep(0.2)
                    timeline = wait_for_recording(viewer, timeout_s=5)
                views = {v.name for v in viewer.get_state().views}
        except ScreenshotUnavailable as exc:
            from sim_bridge.tools.telemetry.screenshot import vulkan_drivers
            if vulkan_drivers():  # a driver is there: a viewer that does not come up is a defect
                raise
            pytest.skip(f"no Vulkan driver for the headless viewer (apt-get install mesa-vulkan-drivers): {exc}")
    finally:
        rec.close()
    assert timeline.start == 0 and timeline.end == 599_000_000  # from the very first row
    assert "Events" in views  # the blueprint came through the server too
    assert read_rrd(rrd).rows("/test/a") == 600


def test_cli_arguments_map_to_sink_config():
    parser = argparse.ArgumentParser()
    add_sink_arguments(parser, default_rrd="logs/fcs.rrd")
    cfg = sink_config_from_args(parser.parse_args(["--connect", "--serve", "9999", "--viewer"]))
    assert cfg.rrd_path == "logs/fcs.rrd" and cfg.serve_port == 9999 and cfg.viewer
    assert cfg.connect_url == "rerun+http://127.0.0.1:9876/proxy"
    assert not sink_config_from_args(parser.parse_args(["--no-telemetry"])).enabled
    cfg = sink_config_from_args(parser.parse_args(["--serve"]))
    assert cfg.serve_port == 9877 and cfg.connect_url is None


@pytest.mark.slow
def test_viewer_spawns_on_a_display_and_receives_the_run(tmp_path, monkeypatch):
    import os
    import shutil
    import signal

    from sim_bridge.tools.telemetry.screenshot import vulkan_drivers

    if not shutil.which("Xvfb") or not vulkan_drivers():
        pytest.skip("needs Xvfb and a Vulkan driver (apt-get install xvfb mesa-vulkan-drivers)")
    read_fd, write_fd = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "1280x800x24"],
                            pass_fds=(write_fd,), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    os.close(write_fd)
    rec = None
    try:
        with os.fdopen(read_fd) as fh:
            display = fh.readline().strip()
        assert display.isdigit(), "Xvfb did not report a display"
        monkeypatch.setenv("DISPLAY", f":{display}")
        port = closed_port()
        rrd = tmp_path / "run.rrd"
        rec = TelemetryRecorder(APP, "rid-viewer", SCHEMA,
                                SinkConfig(rrd_path=rrd, viewer=True, viewer_port=port),
                                telemetry_rate_hz=1000.0).start()
        assert rec.problems == [] and rec.viewer_pid
        paced_pushes(rec, 300, period_s=0)
        summary = rec.close()
        from rerun.experimental import ViewerClient

        viewer = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
        deadline = time.monotonic() + 20
        end = None
        while time.monotonic() < deadline and end != 299_000_000:
            for recording in viewer.get_state().recordings:
                end = next((t.end for t in recording.timelines if t.name == "sim_time"), end)
            time.sleep(0.2)
    finally:
        if rec is not None and rec.viewer_pid:
            try:
                os.killpg(rec.viewer_pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        os.killpg(xvfb.pid, signal.SIGTERM)
        xvfb.wait(timeout=10)
    assert summary["sinks"][1] == f"viewer:rerun+http://127.0.0.1:{port}/proxy"
    assert end == 299_000_000  # the live viewer got every row up to the last one
    assert read_rrd(rrd).rows("/test/a") == 300


def test_compact_telemetry_spec_maps_to_sink_config():
    from fcs.runtime.telemetry.sink import TelemetrySinkError, parse_telemetry_spec

    cfg = parse_telemetry_spec("rrd,connect:rerun+http://10.0.0.2:9000/proxy,serve:9900,viewer",
                               default_rrd="run/fcs.rrd")
    assert cfg.rrd_path == "run/fcs.rrd" and cfg.serve_port == 9900 and cfg.viewer
    assert cfg.connect_url == "rerun+http://10.0.0.2:9000/proxy"
    assert not parse_telemetry_spec("off").enabled
    assert parse_telemetry_spec("rrd:/tmp/x.rrd").rrd_path == "/tmp/x.rrd"
    assert parse_telemetry_spec("connect").connect_url == "rerun+http://127.0.0.1:9876/proxy"
    for bad in ["", "rrd", "bogus", "serve:abc", "serve:70000", "connect:http://x/proxy",
                "off,rrd:/tmp/x.rrd"]:
        with pytest.raises(TelemetrySinkError):
            parse_telemetry_spec(bad)
