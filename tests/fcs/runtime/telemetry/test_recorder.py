"""TelemetryRecorder end to end: real rerun recordings written, then read back."""
import time

import numpy as np
import pytest

from fcs.runtime.telemetry.events import EV_FAILSAFE, EV_MODE_CHANGE, EV_OVERRUN
from sim_bridge.tools.telemetry.readback import read_rrd
from fcs.runtime.telemetry.recorder import TelemetryRecorder
from fcs.runtime.telemetry.schema import (DROPPED_EVENTS_PATH, DROPPED_ROWS_PATH, EVENTS_PATH,
                                  TelemetrySchema)
from fcs.runtime.telemetry.sink import SinkConfig, TelemetrySinkError

pytestmark = pytest.mark.process  # the recorder's drain is a process of its own


APP = "hsv-hil-test"
T0_WALL_NS = 1_800_000_000_000_000_000


def synthetic_schema(n=12):
    return TelemetrySchema.from_tuples(
        [(f"/test/group{k % 3}/ch{k:02d}", f"ch{k}", (10 * k, 200, 255 - 10 * k), "ft")
         for k in range(n)])


def value_of(i, k):
    return 1000.0 * k + 0.25 * i


def run_loop(rec, schema, n_steps, *, pace_every=100, events=()):
    """1 kHz simulated loop; channel k at step i holds value_of(i, k)."""
    row = schema.new_row()
    ks = np.arange(len(schema), dtype=np.float64)
    for i in range(n_steps):
        t_sim = i * 1_000_000
        if rec.due(t_sim):
            np.multiply(ks, 1000.0, out=row)
            row += 0.25 * i
            rec.push(t_sim, T0_WALL_NS + t_sim, row)
        for step, code, value in events:
            if step == i:
                rec.push_event(code, value, t_sim, T0_WALL_NS + t_sim)
        if pace_every and i % pace_every == pace_every - 1:
            time.sleep(0.02)  # let the drain thread run several times during the loop


def test_decimated_run_reads_back_exactly(tmp_path):
    schema = synthetic_schema()
    rrd = tmp_path / "run.rrd"
    rec = TelemetryRecorder(APP, "rid-decimated", schema, SinkConfig(rrd_path=rrd),
                            telemetry_rate_hz=100.0, recording_name="decimated").start()
    events = [(0, EV_MODE_CHANGE, 1.0), (1500, EV_OVERRUN, 2500.0), (2999, EV_FAILSAFE, 3.0)]
    run_loop(rec, schema, 3000, events=events)
    summary = rec.close()

    assert summary["rows_pushed"] == 300 and summary["rows_sent"] == 300
    assert summary["rows_dropped"] == 0 and summary["rows_rejected"] == 0
    assert summary["events_sent"] == 3 and summary["problems"] == []
    assert summary["drains"] >= 3  # the data went out in several blocks

    rrd_data = read_rrd(rrd)
    assert rrd_data.recordings == [(APP, "rid-decimated")]
    assert rrd_data.has_blueprint and rrd_data.has_footer
    steps = np.arange(0, 3000, 10)
    for k, ch in enumerate(schema.channels):
        entity = rrd_data.entities[ch.entity_path]
        assert entity.n_rows == 300, ch.entity_path
        np.testing.assert_array_equal(entity.sim_time_ns, steps * 1_000_000)
        np.testing.assert_array_equal(entity.wall_time_ns, T0_WALL_NS + steps * 1_000_000)
        np.testing.assert_array_equal(entity.values, [value_of(i, k) for i in steps])
        assert entity.static["SeriesLines:names"] == [ch.display_name]
        r, g, b = ch.color
        assert entity.static["SeriesLines:colors"] == [(r << 24) | (g << 16) | (b << 8) | 255]
    dropped = rrd_data.entities[DROPPED_ROWS_PATH]
    assert dropped.n_rows == 300 and not dropped.values.any()
    assert rrd_data.entities[DROPPED_EVENTS_PATH].values.tolist() == [0.0]  # series exists
    log = rrd_data.entities[EVENTS_PATH]
    assert log.n_rows == 3
    assert log.levels == ["INFO", "WARN", "ERROR"]
    assert log.texts[0] == "mode change -> 1" and "2500 us" in log.texts[1]
    np.testing.assert_array_equal(log.sim_time_ns, [0, 1_500_000_000, 2_999_000_000])


def test_full_rate_keeps_every_step(tmp_path):
    schema = synthetic_schema(4)
    rrd = tmp_path / "full.rrd"
    with TelemetryRecorder(APP, "rid-full", schema, SinkConfig(rrd_path=rrd),
                           telemetry_rate_hz=1000.0) as rec:
        run_loop(rec, schema, 2000, pace_every=250)
    data = read_rrd(rrd)
    for ch in schema.channels:
        assert data.rows(ch.entity_path) == 2000
    assert rec.summary()["rows_dropped"] == 0


def test_overflow_drops_are_counted_and_recorded(tmp_path):
    schema = synthetic_schema(3)
    rrd = tmp_path / "overflow.rrd"
    # The drain thread sleeps 30 s, so nothing is drained before close(): the tiny rings fill.
    rec = TelemetryRecorder(APP, "rid-overflow", schema, SinkConfig(rrd_path=rrd),
                            telemetry_rate_hz=1000.0, ring_capacity=8, event_capacity=4,
                            drain_period_s=30.0).start()
    row = schema.new_row()
    accepted = sum(rec.push(i * 1_000_000, T0_WALL_NS, row) for i in range(100))
    events = sum(rec.push_event(EV_MODE_CHANGE, 1.0, 0, T0_WALL_NS) for _ in range(10))
    assert accepted == 8 and events == 4
    summary = rec.close()
    assert summary["rows_dropped"] == 92 and summary["events_dropped"] == 6
    assert summary["rows_sent"] == 8

    data = read_rrd(rrd)
    assert data.rows(schema.paths[0]) == 8
    dropped = data.entities[DROPPED_ROWS_PATH]
    assert dropped.values[-1] == 92.0          # final count, at the end of the run
    assert dropped.sim_time_ns[-1] == 99 * 1_000_000
    assert data.entities[DROPPED_EVENTS_PATH].values[-1] == 6.0
    assert data.rows(EVENTS_PATH) == 4


def test_off_recorder_is_inert_and_lifecycle_is_guarded(tmp_path):
    schema = synthetic_schema(2)
    rec = TelemetryRecorder(APP, "rid-off", schema, SinkConfig()).start()
    assert not rec.enabled
    assert not rec.push(0, 0, schema.new_row()) and not rec.push_event(1, 0.0, 0, 0)
    assert rec.close()["enabled"] is False
    with pytest.raises(RuntimeError, match="twice"):
        rec.start()

    live = TelemetryRecorder(APP, "rid-life", schema, SinkConfig(rrd_path=tmp_path / "l.rrd"))
    live.start()
    live.push(0, 0, schema.new_row())
    first = live.close()
    assert live.close() == first          # idempotent
    assert not live.push(1_000_000_000, 0, schema.new_row())  # ignored after close


def test_bad_arguments_are_clear_errors(tmp_path):
    schema = synthetic_schema(2)
    with pytest.raises(TelemetrySinkError, match="does not exist"):
        TelemetryRecorder(APP, "r", schema, SinkConfig(rrd_path=tmp_path / "no" / "x.rrd")).start()
    with pytest.raises(ValueError, match="recording_id"):
        TelemetryRecorder(APP, "", schema)
    with pytest.raises(TypeError):
        TelemetryRecorder(APP, "r", ["not", "a", "schema"])
    with pytest.raises(ValueError, match="drain_period_s"):
        TelemetryRecorder(APP, "r", schema, drain_period_s=0)
    with pytest.raises(TelemetrySinkError, match="bad viewer URL"):
        SinkConfig(connect_url="http://127.0.0.1:9876")


def test_events_from_a_second_thread_use_their_own_source(tmp_path):
    import threading

    schema = synthetic_schema(2)
    rrd = tmp_path / "threads.rrd"
    rec = TelemetryRecorder(APP, "rid-threads", schema, SinkConfig(rrd_path=rrd)).start()
    link_events = rec.new_event_source()

    def link_thread():
        for i in range(200):
            link_events.push(EV_FAILSAFE, float(i), i * 1_000_000, T0_WALL_NS)
            if i % 20 == 0:
                time.sleep(0.01)

    th = threading.Thread(target=link_thread)
    th.start()
    for i in range(200):
        rec.push_event(EV_MODE_CHANGE, float(i), i * 1_000_000, T0_WALL_NS)
        if i % 20 == 0:
            time.sleep(0.01)
    th.join()
    summary = rec.close()
    assert summary["events_pushed"] == 400 and summary["events_sent"] == 400
    assert summary["events_dropped"] == 0
    log = read_rrd(rrd).entities[EVENTS_PATH]
    assert log.levels.count("ERROR") == 200 and log.levels.count("INFO") == 200
    assert sorted(t for t in log.texts if t.startswith("mode")) == sorted(
        f"mode change -> {i}" for i in range(200))
