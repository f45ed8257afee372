"""Telemetry to rerun without touching the control loop.

The schema (`schema.py`: the channels, their entity paths and styles) fixes each row's layout. The
hot path writes rows of floats and small event codes into preallocated lock-free rings (`ring.py`,
`events.py`, their shared index protocol `spsc.py`) that live in shared memory (`shm_segment.py`,
`ring_storage.py`); `TelemetryRecorder` (`recorder.py`) starts a separate drain PROCESS
(`drain_process.py`, its steps `drain_loop.py`, `drain_supervisor.py`, `drain_protocol.py`) that sends
them to rerun (`drainer.py`) in blocks with `send_columns` on the `sim_time` and `wall_time` timelines
(cheap Arrow columns: `columns.py`), so rerun never runs in, or takes the GIL of, the control process.
Sinks (`sink.py`, opened by the drain process): .rrd file, --connect to a viewer, --serve a gRPC
server, --viewer, or off.
`blueprint.py` builds the dashboard the drain process sends with every recording (its panels chosen
by `panels.py`). Reading an .rrd back, merging a run's files and the headless screenshot are post-run
tools: `sim_bridge.tools.telemetry` (the hot-path benchmark is `sim_bridge.tools.bench.telemetry`).
"""
from importlib import import_module

# Names are imported on first use (PEP 562), so that `python -m fcs.runtime.telemetry.drain_process`
# can set its scheduling before numpy/rerun start their threads, and a process that only
# pushes telemetry does not have to load rerun.
_WHERE = {
    "blueprint": ("DEFAULT_PANELS", "PanelSpec", "build_blueprint", "dashboard_panels"),
    "events": ("EV_FAILSAFE", "EV_INFO", "EV_LINK_DOWN", "EV_LINK_UP", "EV_MODE_CHANGE",
               "EV_OVERRUN", "EV_REJECT", "EV_SCENARIO_STEP", "EV_SENSOR_LOSS", "EventLogRing",
               "EventTable", "default_event_table"),
    "recorder": ("TelemetryRecorder",),
    "ring": ("Decimator", "TelemetryRing"),
    "schema": ("DROPPED_EVENTS_PATH", "DROPPED_ROWS_PATH", "EVENTS_PATH", "Channel",
               "SchemaError", "TelemetrySchema"),
    "sink": ("SinkConfig", "TelemetrySinkError", "add_sink_arguments", "display_available",
             "parse_telemetry_spec", "sink_config_from_args"),
}
_MODULE_OF = {name: module for module, names in _WHERE.items() for name in names}


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'fcs.runtime.telemetry' has no attribute {name!r}")
    value = getattr(import_module(f"fcs.runtime.telemetry.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_MODULE_OF))


__all__ = [
    "Channel", "TelemetrySchema", "SchemaError", "DROPPED_ROWS_PATH", "DROPPED_EVENTS_PATH",
    "EVENTS_PATH", "TelemetryRing", "Decimator", "EventLogRing", "EventTable",
    "default_event_table", "EV_MODE_CHANGE", "EV_OVERRUN", "EV_REJECT", "EV_FAILSAFE",
    "EV_SCENARIO_STEP", "EV_SENSOR_LOSS", "EV_LINK_UP", "EV_LINK_DOWN", "EV_INFO",
    "TelemetryRecorder", "SinkConfig", "TelemetrySinkError", "add_sink_arguments",
    "sink_config_from_args", "parse_telemetry_spec", "display_available", "build_blueprint", "dashboard_panels",
    "PanelSpec", "DEFAULT_PANELS",
]
