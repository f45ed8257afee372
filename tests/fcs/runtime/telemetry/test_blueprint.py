"""Dashboard layout: panels follow the schemas in use, nothing references a missing entity."""
import pytest
import rerun.blueprint as rrb

from fcs.runtime.telemetry.blueprint import PanelSpec, build_blueprint, dashboard_panels
from sim_bridge.tools.telemetry.readback import read_rrd
from fcs.runtime.telemetry.recorder import TelemetryRecorder
from fcs.runtime.telemetry.schema import DROPPED_EVENTS_PATH, DROPPED_ROWS_PATH, TelemetrySchema
from fcs.runtime.telemetry.sink import SinkConfig
from synthetic_telemetry import example_fcs_schema, example_plant_schema


def schema(*paths):
    return TelemetrySchema.from_tuples([(p, p.rsplit("/", 1)[1], (9, 9, 9), "") for p in paths])


def test_panels_only_hold_existing_entities_and_empty_panels_are_left_out():
    fcs = schema("/fcs/cmd/h_cmd_ft", "/fcs/dsc/S1", "/fcs/dsc/z2", "/misc/thing")
    plant = schema("/vehicle/state/h_ft", "/vehicle/state/V_fps")
    panels = dict(dashboard_panels(fcs, plant))
    assert panels["Altitude [ft]"] == ["/vehicle/state/h_ft", "/fcs/cmd/h_cmd_ft"]
    assert panels["Speed [ft/s]"] == ["/vehicle/state/V_fps"]
    assert panels["DSC surface errors"] == ["/fcs/dsc/S1", "/fcs/dsc/z2"]
    assert panels["Other"] == ["/misc/thing"]  # unclaimed channels are still shown
    assert panels["Telemetry health [count]"] == [DROPPED_ROWS_PATH, DROPPED_EVENTS_PATH]
    assert "NN weight norms" not in panels and "Pitch rate [deg/s]" not in panels
    every = [p for members in panels.values() for p in members]
    assert len(every) == len(set(every))  # each entity in exactly one panel


def test_custom_panels_and_schema_union_without_duplicates():
    a = schema("/x/one", "/x/two")
    b = schema("/x/two", "/y/three")
    panels = dashboard_panels(a, b, panels=(PanelSpec("X", ("/x/",)),),
                              include_recorder_paths=False)
    assert panels == [("X", ["/x/one", "/x/two"]), ("Other", ["/y/three"])]


def test_example_schemas_fill_every_default_panel_and_nothing_is_left_over():
    panels = dict(dashboard_panels(example_fcs_schema(), example_plant_schema()))
    assert "Other" not in panels
    assert len(panels) == 16
    assert panels["Observer error [deg]"] == ["/observer_error/gamma_deg",
                                              "/observer_error/alpha_deg"]


def test_build_blueprint_needs_a_schema_and_returns_a_rerun_blueprint():
    assert isinstance(build_blueprint(example_fcs_schema()), rrb.Blueprint)
    with pytest.raises(ValueError):
        build_blueprint()


@pytest.mark.process
def test_the_recording_carries_the_dashboard(tmp_path):
    s = schema("/vehicle/state/h_ft", "/fcs/cmd/h_cmd_ft", "/fcs/timing/compute_us")
    rrd = tmp_path / "bp.rrd"
    with TelemetryRecorder("hsv-hil-test", "rid-bp", s, SinkConfig(rrd_path=rrd)) as rec:
        rec.push(0, 0, s.new_row())
    data = read_rrd(rrd)
    views = {v.name: v for v in data.blueprint_views}
    assert set(views) == {"Altitude [ft]", "Loop timing [us]", "Telemetry health [count]",
                          "Events"}
    assert views["Altitude [ft]"].view_class == "TimeSeries"
    assert views["Loop timing [us]"].queries == ["/fcs/timing/compute_us"]
    assert views["Events"].view_class == "TextLog"
