"""Every event code of each process is registered once (a duplicate code would stop the process at
start-up, when its telemetry is built)."""
from fcs.app.telemetry import fcs_event_table
from sim_bridge.app.telemetry import plant_event_table


def test_the_fcs_and_plant_event_tables_build_with_distinct_codes():
    from fcs.app.node import EV_FLOOD, EV_STALL
    from fcs.app.standby import EV_LANE_ACTIVE
    from sim_bridge.app.lane_links import EV_LANE_TO_B
    from sim_bridge.app.node import EV_FLOOD as EV_PLANT_FLOOD
    fcs, plant = fcs_event_table(), plant_event_table()      # raise on a code registered twice
    assert all(code in fcs for code in (EV_STALL, EV_FLOOD, EV_LANE_ACTIVE))
    assert all(code in plant for code in (EV_PLANT_FLOOD, EV_LANE_TO_B))
