"""Which time-series panels a dashboard has and which entities each one shows (no rerun import).

`dashboard_panels(*schemas)` decides it from the schemas actually in use, so a panel never references
a missing entity and a panel with nothing to show is left out; channels no panel claims land in
"Other". fcs.runtime.telemetry.blueprint turns the result into a rerun blueprint.
"""
from __future__ import annotations

from dataclasses import dataclass

from fcs.runtime.telemetry.schema import DROPPED_EVENTS_PATH, DROPPED_ROWS_PATH, TelemetrySchema


@dataclass(frozen=True)
class PanelSpec:
    """A time-series panel: title and the entity paths (exact, or prefixes ending in '/')."""

    title: str
    members: tuple[str, ...]


# Order = layout order. A path is claimed by the first panel that lists it.
DEFAULT_PANELS: tuple[PanelSpec, ...] = (
    PanelSpec("Altitude [ft]", ("/vehicle/state/h_ft", "/fcs/cmd/h_cmd_ft",
                                "/fcs/cmd/h_filtered_ft", "/fcs/estimate/h_ft")),
    PanelSpec("Speed [ft/s]", ("/vehicle/state/V_fps", "/fcs/cmd/V_cmd_fps",
                               "/fcs/cmd/V_filtered_fps")),
    PanelSpec("Flight-path angle [deg]", ("/vehicle/state/gamma_deg", "/fcs/estimate/gamma_deg",
                                          "/fcs/cmd/gamma_demand_deg")),
    PanelSpec("Angle of attack [deg]", ("/vehicle/state/alpha_deg", "/fcs/estimate/alpha_deg")),
    PanelSpec("Pitch rate [deg/s]", ("/vehicle/state/q_degps", "/fcs/estimate/q_degps")),
    PanelSpec("Pitch angle [deg]", ("/vehicle/state/theta_deg",)),
    PanelSpec("Observer error [deg]", ("/observer_error/",)),
    PanelSpec("Elevator [deg]", ("/fcs/cmd/elevator_deg", "/vehicle/state/elevator_deg")),
    PanelSpec("Throttle [-]", ("/fcs/cmd/throttle", "/vehicle/state/beta")),
    PanelSpec("DSC surface errors", ("/fcs/dsc/",)),
    PanelSpec("NN weight norms", ("/fcs/nn/",)),
    PanelSpec("Loop timing [us]", ("/fcs/timing/period_error_us", "/fcs/timing/compute_us",
                                   "/fcs/timing/latency_us")),
    PanelSpec("Overruns [count]", ("/fcs/timing/overruns",)),
    PanelSpec("Link rates [Hz]", ("/link/rx_rate_hz", "/link/tx_rate_hz")),
    PanelSpec("Link rejects / resends [count]", ("/link/rejects/", "/link/rejects",
                                                 "/link/resends")),
    PanelSpec("Telemetry health [count]", (DROPPED_ROWS_PATH, DROPPED_EVENTS_PATH)),
)


def _matches(member: str, path: str) -> bool:
    return path.startswith(member) if member.endswith("/") else path == member


def dashboard_panels(*schemas: TelemetrySchema,
                     panels: tuple[PanelSpec, ...] = DEFAULT_PANELS,
                     include_recorder_paths: bool = True) -> list[tuple[str, list[str]]]:
    """[(title, [entity paths])] of the non-empty panels, plus "Other" for unclaimed paths."""
    paths: list[str] = []
    for schema in schemas:
        for path in schema.paths:
            if path not in paths:
                paths.append(path)
    if include_recorder_paths:
        paths += [DROPPED_ROWS_PATH, DROPPED_EVENTS_PATH]
    claimed: set[str] = set()
    out: list[tuple[str, list[str]]] = []
    for panel in panels:
        members: list[str] = []  # in the panel's member order, prefixes in schema order
        for member in panel.members:
            members += [p for p in paths if p not in claimed and p not in members
                        and _matches(member, p)]
        if members:
            claimed.update(members)
            out.append((panel.title, members))
    other = [p for p in paths if p not in claimed]
    if other:
        out.append(("Other", other))
    return out
