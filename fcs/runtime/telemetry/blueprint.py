"""The rerun dashboard (blueprint) sent with every recording.

`dashboard_panels(*schemas)` decides which time-series panels exist and which entities each
one shows, from the schemas actually in use, so a panel never references a missing entity and
a panel with nothing to show is left out; channels no panel claims land in "Other".
`build_blueprint(*schemas)` turns that into a `rerun.blueprint.Blueprint`: a grid of
time-series views above the event log (TextLog view of /events), time panel on `sim_time`.

Pass the schemas of BOTH processes when one blueprint should cover the whole run.
"""
from __future__ import annotations

import rerun.blueprint as rrb

from fcs.runtime.telemetry.columns import SIM_TIMELINE
from fcs.runtime.telemetry.panels import DEFAULT_PANELS, PanelSpec, dashboard_panels
from fcs.runtime.telemetry.schema import EVENTS_PATH, TelemetrySchema

__all__ = ["DEFAULT_PANELS", "PanelSpec", "build_blueprint", "dashboard_panels"]


def build_blueprint(*schemas: TelemetrySchema,
                    panels: tuple[PanelSpec, ...] = DEFAULT_PANELS,
                    include_events: bool = True) -> rrb.Blueprint:
    """Dashboard for the given schemas: time-series grid, event log, time panel on sim_time."""
    if not schemas:
        raise ValueError("build_blueprint needs at least one schema")
    views = [rrb.TimeSeriesView(name=title, origin="/", contents=members)
             for title, members in dashboard_panels(*schemas, panels=panels)]
    grid = rrb.Grid(*views, name="Telemetry")
    if include_events:
        root = rrb.Vertical(grid, rrb.TextLogView(name="Events", origin=EVENTS_PATH),
                            row_shares=[4, 1], name="Dashboard")
    else:
        root = grid
    return rrb.Blueprint(root, rrb.TimePanel(timeline=SIM_TIMELINE, play_state="following"),
                         rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"),
                         auto_views=False, auto_layout=False)
