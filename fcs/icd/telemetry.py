"""What both processes publish to telemetry: entity paths, units, sources, and the run's dashboard.

This is part of the interface between the processes and the people watching them: the fcs logs its
signals (fcs.law.signals.FcsSignals, by name), its networks' weight norms and its own status; the
plant logs the true vehicle and its status; both log their link's rejects by reason. Every channel
says where its value comes from, so the processes fill rows by name (checked when the telemetry is
built), never by position. `run_blueprint` is the dashboard of a whole run (both processes).
"""
from __future__ import annotations

from fcs.icd import reasons as R
from fcs.runtime.telemetry.panels import PanelSpec
from fcs.runtime.telemetry.schema import DROPPED_EVENTS_PATH, DROPPED_ROWS_PATH, TelemetrySchema

DEG = 57.29577951308232
_ORANGE, _RED, _GREEN, _BLUE, _PURPLE, _GREY = ((255, 165, 60), (230, 70, 70), (80, 200, 120),
                                               (90, 140, 255), (180, 110, 230), (170, 170, 170))

# (entity path, label, colour, unit, signal of FcsSignals, scale)
FCS_SIGNAL_CHANNELS = (
    ("/fcs/estimate/gamma_deg", "gamma estimate", _ORANGE, "deg", "gamma_est_rad", DEG),
    ("/fcs/estimate/alpha_deg", "alpha estimate", _ORANGE, "deg", "alpha_est_rad", DEG),
    ("/fcs/estimate/h_ft", "h estimate", _ORANGE, "ft", "h_hat_ft", 1.0),
    ("/fcs/estimate/q_degps", "q estimate", _ORANGE, "deg/s", "q_hat_radps", DEG),
    ("/fcs/cmd/h_cmd_ft", "h command", _RED, "ft", "h_cmd_ft", 1.0),
    ("/fcs/cmd/h_filtered_ft", "h_d filtered", _GREEN, "ft", "h_d_ft", 1.0),
    ("/fcs/cmd/V_cmd_fps", "V command", _RED, "ft/s", "V_cmd_fps", 1.0),
    ("/fcs/cmd/V_filtered_fps", "V_d filtered", _GREEN, "ft/s", "V_d_fps", 1.0),
    ("/fcs/cmd/gamma_demand_deg", "gamma demand (24)", _RED, "deg", "gamma_d_rad", DEG),
    ("/fcs/cmd/elevator_deg", "elevator command", _RED, "deg", "elevator_rad", DEG),
    ("/fcs/cmd/throttle", "throttle command", _RED, "", "throttle", 1.0),
    ("/fcs/dsc/S1", "S1", _RED, "rad", "S1", 1.0),
    ("/fcs/dsc/S2", "S2", _GREEN, "rad", "S2", 1.0),
    ("/fcs/dsc/S3", "S3", _BLUE, "rad/s", "S3", 1.0),
    ("/fcs/dsc/z2", "z2", _ORANGE, "rad", "z2", 1.0),
    ("/fcs/dsc/z3", "z3", _PURPLE, "rad/s", "z3", 1.0),
    ("/fcs/mode/safe", "safe mode", _RED, "", "safe_mode", 1.0),
)
# (entity path, label, colour, unit, field of the fcs node's status record)
FCS_STATUS_CHANNELS = (
    ("/fcs/timing/period_error_us", "fcs period error", _ORANGE, "us", "period_error_us"),
    ("/fcs/timing/compute_us", "fcs control compute", _BLUE, "us", "compute_us"),
    ("/fcs/timing/overruns", "fcs overruns", _RED, "count", "overruns"),
    ("/fcs/timing/late_samples", "late samples", _PURPLE, "count", "late_samples"),
    ("/link/fcs/rx_rate_hz", "fcs rx", _GREEN, "Hz", "rx_rate_hz"),
    ("/link/fcs/tx_rate_hz", "fcs tx", _BLUE, "Hz", "tx_rate_hz"),
    ("/link/fcs/rejects/foreign_source", "fcs rejects foreign_source", _RED, "count", "foreign_in"),
    ("/link/fcs/kernel_drops", "fcs kernel drops", _RED, "count", "kernel_drops"),
    ("/link/fcs/unwanted_hz", "fcs unwanted datagrams", _RED, "Hz", "unwanted_hz"),
)
NN_COLOURS = (_RED, _GREEN, _BLUE, _ORANGE, _PURPLE, _GREY)
# (entity path, label, colour, unit, field of the plant node's status record)
PLANT_STATUS_CHANNELS = (
    ("/vehicle/state/h_ft", "h true", _BLUE, "ft", "h_ft"),
    ("/vehicle/state/V_fps", "V true", _BLUE, "ft/s", "V_fps"),
    ("/vehicle/state/gamma_deg", "gamma true", _BLUE, "deg", "gamma_deg"),
    ("/vehicle/state/alpha_deg", "alpha true", _BLUE, "deg", "alpha_deg"),
    ("/vehicle/state/q_degps", "q true", _BLUE, "deg/s", "q_degps"),
    ("/vehicle/state/theta_deg", "theta true", _BLUE, "deg", "theta_deg"),
    ("/vehicle/state/beta", "throttle (engine)", _BLUE, "", "beta"),
    ("/vehicle/state/elevator_deg", "elevator applied", _BLUE, "deg", "elevator_deg"),
    ("/vehicle/failsafe", "plant failsafe", _RED, "", "failsafe"),
    ("/fcs/timing/latency_us", "sensor-to-actuator latency", _PURPLE, "us", "latency_us"),
    ("/link/plant/rx_rate_hz", "plant rx", _ORANGE, "Hz", "rx_rate_hz"),
    ("/link/plant/tx_rate_hz", "plant tx", _GREEN, "Hz", "tx_rate_hz"),
    ("/link/plant/resends", "plant resends", _GREY, "count", "resends"),
    ("/link/plant/late_commands", "late commands", _ORANGE, "count", "late_commands"),
    ("/link/plant/kernel_drops", "plant kernel drops", _RED, "count", "kernel_drops"),
    ("/link/plant/unwanted_hz", "plant unwanted datagrams", _RED, "Hz", "unwanted_hz"),
)
REJECT_CHANNELS = ("bad_crc", "unsigned", "bad_signature", "replay", "wrong_system", "non_finite",
                   "out_of_range", "stale_step", "duplicate", "truncated", "not_mavlink", "unknown_msgid")
REJECT_CODES = tuple(R.REASON_NAMES.index(n) for n in REJECT_CHANNELS)


def reject_rows(side: str) -> list[tuple]:
    return [(f"/link/{side}/rejects/{n}", f"{side} rejects {n}", _RED, "count") for n in REJECT_CHANNELS]


def fcs_schema(networks: tuple[str, ...]) -> TelemetrySchema:
    """The fcs's channels: its signals, the weight norm of each of `networks`, its status, its rejects."""
    rows = [c[:4] for c in FCS_SIGNAL_CHANNELS]
    rows += [(f"/fcs/nn/{n}", f"|theta {n}|", NN_COLOURS[i % len(NN_COLOURS)], "") for i, n in enumerate(networks)]
    rows += [c[:4] for c in FCS_STATUS_CHANNELS]
    rows += reject_rows("fcs")
    return TelemetrySchema.from_tuples(rows)


def plant_schema() -> TelemetrySchema:
    """The plant's channels: the true vehicle, its status, its rejects."""
    return TelemetrySchema.from_tuples([c[:4] for c in PLANT_STATUS_CHANNELS] + reject_rows("plant"))


def observer_error_schema() -> TelemetrySchema:
    """Truth - estimate, computed after the run from both processes' histories (hsv run)."""
    return TelemetrySchema.from_tuples([
        ("/observer_error/gamma_deg", "gamma truth - estimate", _PURPLE, "deg"),
        ("/observer_error/alpha_deg", "alpha truth - estimate", _ORANGE, "deg"),
    ])


# The run's dashboard: which panels exist and which entities each one shows (exact paths or prefixes).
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
                                  "/link/plant/tx_rate_hz", "/link/fcs/unwanted_hz", "/link/plant/unwanted_hz")),
    PanelSpec("Link rejects, kernel drops, resends, late commands [count]", (
        "/link/fcs/rejects/", "/link/plant/rejects/", "/link/fcs/kernel_drops", "/link/plant/kernel_drops",
        "/link/plant/resends", "/link/plant/late_commands")),
    PanelSpec("Telemetry health [count]", (DROPPED_ROWS_PATH, DROPPED_EVENTS_PATH)),
)


def run_blueprint(networks: tuple[str, ...]):
    """The whole run's dashboard (both processes' channels and the observer error)."""
    from fcs.runtime.telemetry.blueprint import build_blueprint  # loads rerun's blueprint API: only when sent
    return build_blueprint(plant_schema(), fcs_schema(networks), observer_error_schema(), panels=RUN_PANELS)


def fill_rejects(out, counts) -> None:
    """out[i] = the count of REJECT_CHANNELS[i] in `counts` (datagrams by reason code)."""
    for i, code in enumerate(REJECT_CODES):
        out[i] = counts[code]
