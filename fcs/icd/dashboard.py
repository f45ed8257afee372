"""The run's rerun dashboard: which panels exist and which entities each one shows.

The paths are the naming convention of both processes' telemetry (fcs.app.telemetry,
sim_bridge.app.telemetry); a panel lists exact paths or prefixes ending in '/'.
"""
from __future__ import annotations

from fcs.runtime.telemetry.blueprint import PanelSpec
from fcs.runtime.telemetry.schema import DROPPED_EVENTS_PATH, DROPPED_ROWS_PATH

RUN_PANELS: tuple[PanelSpec, ...] = (
    PanelSpec("Altitude [ft]: true, command, filtered demand", (
        "/vehicle/state/h_ft", "/fcs/cmd/h_cmd_ft", "/fcs/cmd/h_filtered_ft", "/fcs/estimate/h_ft")),
    PanelSpec("Speed [ft/s]: true, command, filtered demand", (
        "/vehicle/state/V_fps", "/fcs/cmd/V_cmd_fps", "/fcs/cmd/V_filtered_fps")),
    PanelSpec("Flight-path angle [deg]: true vs estimated, demand", (
        "/vehicle/state/gamma_deg", "/fcs/estimate/gamma_deg", "/fcs/cmd/gamma_demand_deg")),
    PanelSpec("Angle of attack [deg]: true vs estimated", (
        "/vehicle/state/alpha_deg", "/fcs/estimate/alpha_deg")),
    PanelSpec("Observer error, truth - estimate [deg]", ("/observer_error/",)),
    PanelSpec("Pitch rate [deg/s] / pitch [deg]", (
        "/vehicle/state/q_degps", "/fcs/estimate/q_degps", "/vehicle/state/theta_deg")),
    PanelSpec("Elevator [deg]: command, applied", ("/fcs/cmd/elevator_deg", "/vehicle/state/elevator_deg")),
    PanelSpec("Throttle [-]: command, engine", ("/fcs/cmd/throttle", "/vehicle/state/beta")),
    PanelSpec("DSC surface errors and filters", ("/fcs/dsc/",)),
    PanelSpec("NN weight norms", ("/fcs/nn/",)),
    PanelSpec("Timing [us]", ("/fcs/timing/period_error_us", "/fcs/timing/compute_us",
                              "/fcs/timing/latency_us")),
    PanelSpec("Overruns, late samples, modes", ("/fcs/timing/overruns", "/fcs/timing/late_samples",
                                                "/fcs/mode/", "/vehicle/failsafe")),
    PanelSpec("Link rates [Hz]", ("/link/fcs/rx_rate_hz", "/link/fcs/tx_rate_hz", "/link/plant/rx_rate_hz",
                                  "/link/plant/tx_rate_hz")),
    PanelSpec("Link rejects, resends, late commands [count]", (
        "/link/fcs/rejects/", "/link/plant/rejects/", "/link/plant/resends", "/link/plant/late_commands")),
    PanelSpec("Telemetry health [count]", (DROPPED_ROWS_PATH, DROPPED_EVENTS_PATH)),
)
