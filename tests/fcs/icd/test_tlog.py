"""The .tlog writer: read back by pymavlink's mavutil, survives SIGKILL, never blocks when full."""
from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fcs.law.records import ActuatorCommand, SensorSample
from fcs.icd.codec import fcs_codec, plant_codec
from fcs.icd.dialect_loader import register_with_mavutil
from fcs.icd.tlog_writer import TlogWriter

KEY = bytes(range(50, 82))
T0_US = 1_750_000_000_000_000  # 2025-06-15, us since the Unix epoch


def read_tlog(path: Path):
    """All messages of a tlog through pymavlink's own reader, with the project dialect."""
    register_with_mavutil()
    from pymavlink import mavutil
    conn = mavutil.mavlink_connection(str(path), dialect="hsv")
    out = []
    while True:
        m = conn.recv_match(blocking=False)
        if m is None:
            break
        out.append(m)
    conn.close()
    return out


def traffic(n: int):
    """n sensor frames (plant) and n command frames (fcs), interleaved, plus one heartbeat."""
    plant_enc, _ = plant_codec(KEY)
    fcs_enc, _ = fcs_codec(KEY)
    d = register_with_mavutil()
    frames = [bytes(fcs_enc.encode_message(d.MAVLink_heartbeat_message(1, 0, 0, 0, 4, 3)))]
    s, c = SensorSample(), ActuatorCommand()
    for k in range(n):
        s.step, s.V_fps, s.h_ft = k, 15060.0 + k, 110000.0 + 0.5 * k
        frames.append(bytes(plant_enc.encode_sensor(s)))
        c.step, c.elevator_rad, c.throttle = k, -0.007, 0.17 + k * 1e-4
        frames.append(bytes(fcs_enc.encode_command(c)))
    return frames


def test_mavutil_reads_back_every_message_written(tmp_path):
    path = tmp_path / "run.tlog"
    frames = traffic(500)
    with TlogWriter(path) as w:
        for i, f in enumerate(frames):
            assert w.append(f, T0_US + 1000 * i)
    assert w.frames_appended == len(frames) and w.frames_dropped == 0
    assert w.bytes_written == sum(8 + len(f) for f in frames) == path.stat().st_size
    msgs = read_tlog(path)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT"] + ["HSV_SENSOR", "HSV_ACTUATOR"] * 500
    assert [m.get_msgbuf() for m in msgs] == frames  # the raw frames, byte for byte
    assert msgs[1].step == 0 and msgs[-2].step == 499 and msgs[-1].step == 499
    assert msgs[-2].airspeed == pytest.approx((15060.0 + 499) * 0.3048, rel=1e-7)
    assert msgs[5]._timestamp == pytest.approx((T0_US + 5000) * 1e-6)


@pytest.mark.process
def test_sigkilled_writer_leaves_a_readable_file(tmp_path):
    path = tmp_path / "killed.tlog"
    n_frames = 2001
    code = f"""
import sys, time
sys.path.insert(0, {str(Path(__file__).parent)!r})
from test_tlog import traffic
from fcs.icd.tlog_writer import TlogWriter
frames = traffic(1000)
w = TlogWriter({str(path)!r}, flush_period_s=0.1)
for f in frames:
    w.append(f)
print(sum(8 + len(f) for f in frames), flush=True)
time.sleep(600)  # never closes: killed by the test
"""
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        expected_bytes = int(proc.stdout.readline())
        deadline = time.monotonic() + 30.0  # bound only; the writer flushes every 0.1 s
        while time.monotonic() < deadline:
            if path.exists() and path.stat().st_size >= expected_bytes:
                break
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    assert path.stat().st_size == expected_bytes
    msgs = read_tlog(path)
    assert len(msgs) == n_frames and msgs[-1].get_type() == "HSV_ACTUATOR" and msgs[-1].step == 999


def test_full_ring_drops_and_counts_instead_of_blocking(tmp_path):
    path = tmp_path / "small.tlog"
    frame = traffic(1)[1]
    w = TlogWriter(path, capacity_bytes=4096, flush_period_s=0.2)
    attempts = 5000
    results = [w.append(frame, T0_US + i) for i in range(attempts)]
    w.close()
    assert w.frames_appended + w.frames_dropped == attempts
    assert w.frames_dropped > 0 and w.frames_appended == sum(results)
    assert not w.append(frame)  # after close: counted as dropped, no exception
    data = path.read_bytes()
    rec = 8 + len(frame)
    assert len(data) == rec * w.frames_appended
    stamps = [struct.unpack(">Q", data[i:i + 8])[0] for i in range(0, len(data), rec)]
    assert all(data[i + 8:i + rec] == frame for i in range(0, len(data), rec))
    assert stamps == sorted(stamps)  # kept frames in order, none torn


def test_records_wrapping_around_the_ring_are_written_intact(tmp_path):
    path = tmp_path / "wrap.tlog"
    frames = traffic(60)  # ~7.6 kB of records through a 4 kB ring: wraps at odd offsets
    w = TlogWriter(path, capacity_bytes=4096, flush_period_s=0.05)
    written = 0
    for i, f in enumerate(frames):
        deadline = time.monotonic() + 10.0
        while not w.append(f, T0_US + i):  # ring full: wait for the writer thread (bounded)
            w.frames_dropped -= 1
            assert time.monotonic() < deadline, "writer thread stalled"
            time.sleep(0.01)
        written += 8 + len(f)
    w.close()
    assert w.frames_dropped == 0 and w.bytes_written == written
    assert [m.get_msgbuf() for m in read_tlog(path)] == frames


def test_bad_configuration_is_refused(tmp_path):
    with pytest.raises(ValueError, match="capacity"):
        TlogWriter(tmp_path / "a.tlog", capacity_bytes=100)
    with pytest.raises(ValueError, match="flush_period_s"):
        TlogWriter(tmp_path / "b.tlog", flush_period_s=1.0)
