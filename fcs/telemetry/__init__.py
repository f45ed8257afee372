"""Telemetry to rerun without touching the control loop.

The hot path writes rows of floats and small event codes into preallocated lock-free rings
(`ring.py`, `events.py`); a drain thread in `TelemetryRecorder` (`recorder.py`) sends them to
rerun in blocks with `send_columns` on the `sim_time` and `wall_time` timelines. Sinks
(`sink.py`): .rrd file, --connect to a viewer, --serve a gRPC server, --viewer, or off.
`blueprint.py` builds the dashboard, `readback.py` reads an .rrd back, `merge.py` merges the
per-process files of a run, `bench.py` measures the hot-path cost, `screenshot.py` renders a
dashboard PNG with the bundled viewer in headless mode.
"""
from fcs.telemetry.blueprint import DEFAULT_PANELS, PanelSpec, build_blueprint, dashboard_panels
from fcs.telemetry.events import (EV_FAILSAFE, EV_INFO, EV_LINK_DOWN, EV_LINK_UP,
                                  EV_MODE_CHANGE, EV_OVERRUN, EV_REJECT, EV_SCENARIO_STEP,
                                  EV_SENSOR_LOSS, EventRing, EventTable, default_event_table)
from fcs.telemetry.merge import MergeError, merge_rrd
from fcs.telemetry.readback import EntityData, RrdContents, read_rrd
from fcs.telemetry.recorder import TelemetryRecorder
from fcs.telemetry.ring import Decimator, TelemetryRing
from fcs.telemetry.schema import (DROPPED_EVENTS_PATH, DROPPED_ROWS_PATH, EVENTS_PATH, Channel,
                                  SchemaError, TelemetrySchema)
from fcs.telemetry.sink import (SinkConfig, TelemetrySinkError, add_sink_arguments,
                                display_available, parse_telemetry_spec, sink_config_from_args)

__all__ = [
    "Channel", "TelemetrySchema", "SchemaError", "DROPPED_ROWS_PATH", "DROPPED_EVENTS_PATH",
    "EVENTS_PATH", "TelemetryRing", "Decimator", "EventRing", "EventTable",
    "default_event_table", "EV_MODE_CHANGE", "EV_OVERRUN", "EV_REJECT", "EV_FAILSAFE",
    "EV_SCENARIO_STEP", "EV_SENSOR_LOSS", "EV_LINK_UP", "EV_LINK_DOWN", "EV_INFO",
    "TelemetryRecorder", "SinkConfig", "TelemetrySinkError", "add_sink_arguments",
    "sink_config_from_args", "parse_telemetry_spec", "display_available", "build_blueprint", "dashboard_panels",
    "PanelSpec", "DEFAULT_PANELS", "read_rrd", "RrdContents", "EntityData", "merge_rrd",
    "MergeError",
]
