"""Schema validation, event table rendering and the event ring."""
import numpy as np
import pytest

from fcs.runtime.telemetry.events import (EV_MODE_CHANGE, EV_OVERRUN, EventLogRing, EventTable,
                                  default_event_table)
from fcs.runtime.telemetry.schema import (DROPPED_ROWS_PATH, Channel, SchemaError, TelemetrySchema)


def test_schema_indexes_channels_in_order_and_formats_display_names():
    schema = TelemetrySchema.from_tuples([
        ("/vehicle/state/h_ft", "h", (0, 0, 255), "ft"),
        ("/fcs/cmd/throttle", "throttle", (255, 0, 0, 128), ""),
    ])
    assert schema.index("/fcs/cmd/throttle") == 1
    assert "/vehicle/state/h_ft" in schema and len(schema) == 2
    assert schema.channels[0].display_name == "h [ft]"
    assert schema.channels[1].display_name == "throttle"
    row = schema.new_row()
    assert row.shape == (2,) and row.dtype == np.float64 and np.isnan(row).all()
    with pytest.raises(SchemaError, match="not in the telemetry schema"):
        schema.index("/nope")


@pytest.mark.parametrize("path", ["vehicle/h", "/vehicle/h/", "/vehicle/h ft", "/a//b", ""])
def test_bad_entity_paths_are_refused(path):
    with pytest.raises(SchemaError):
        Channel(path, "x", (1, 2, 3), "ft")


@pytest.mark.parametrize("color", [(1, 2), (0, 0, 256), (0.5, 0, 0), (1, 2, 3, 4, 5)])
def test_bad_colors_are_refused(color):
    with pytest.raises(SchemaError, match="color"):
        Channel("/a/b", "x", color, "")


def test_duplicates_reserved_paths_and_empty_schema_are_refused():
    ch = Channel("/a/b", "x", (1, 2, 3), "")
    with pytest.raises(SchemaError, match="duplicate"):
        TelemetrySchema([ch, ch])
    with pytest.raises(SchemaError, match="recorder itself"):
        TelemetrySchema([Channel(DROPPED_ROWS_PATH, "d", (1, 2, 3), "")])
    with pytest.raises(SchemaError):
        TelemetrySchema([])
    with pytest.raises(SchemaError, match="expected Channel"):
        TelemetrySchema([("/a/b", "x", (1, 2, 3), "")])
    with pytest.raises(SchemaError, match="label"):
        Channel("/a/b", " ", (1, 2, 3), "")


def test_default_event_table_renders_text_and_level():
    table = default_event_table()
    assert table.render(EV_MODE_CHANGE, 2.0) == ("mode change -> 2", "INFO")
    text, level = table.render(EV_OVERRUN, 1534.4)
    assert level == "WARN" and "1534 us" in text


def test_unknown_codes_and_broken_formats_are_counted_not_raised():
    table = EventTable({10: ("ERROR", "bad {nope}"), 11: ("INFO", lambda v: 1 / 0)})
    text, level = table.render(99, 1.5)
    assert level == "WARN" and "unknown event code 99" in text
    assert table.unknown_codes == 1
    assert "format error" in table.render(10, 0.0)[0]
    assert "format error" in table.render(11, 0.0)[0]
    assert table.format_errors == 2
    assert table.render(10, float("nan"))[1] == "ERROR"


def test_register_extends_and_guards_the_table():
    table = default_event_table()
    table.register(2, "CRITICAL", lambda v: f"custom {v:.1f}")  # 1..99 are free for callers
    assert table.render(2, 2.25) == ("custom 2.2", "CRITICAL")
    with pytest.raises(ValueError, match="already registered"):
        table.register(EV_MODE_CHANGE, "INFO", "x")
    table.register(EV_MODE_CHANGE, "WARN", "mode {ivalue}!", replace=True)
    assert table.render(EV_MODE_CHANGE, 3.0) == ("mode 3!", "WARN")
    for bad in [(0, "INFO", "x"), (True, "INFO", "x"), (5.0, "INFO", "x"), (7, "LOUD", "x"),
                (7, "INFO", 42)]:
        with pytest.raises(ValueError):
            table.register(*bad)


def test_event_ring_fifo_drop_and_reject():
    ring = EventLogRing(capacity=4)
    for i in range(6):
        ring.push(i + 1, i * 0.5, i * 1000, i)
    assert ring.dropped == 2 and ring.pending() == 4
    assert not ring.push("x", 0.0, 0, 0) and ring.rejected == 0  # full: counted as dropped
    out = [np.zeros(4, np.int32), np.zeros(4), np.zeros(4, np.int64), np.zeros(4, np.int64)]
    assert ring.drain(*out) == 4
    assert list(out[0]) == [1, 2, 3, 4] and list(out[2]) == [0, 1000, 2000, 3000]
    assert not ring.push(None, 0.0, 0, 0) and ring.rejected == 1
    assert ring.push(7, 1.0, 5, 5) and ring.pending() == 1
