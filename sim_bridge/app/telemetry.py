"""The plant's telemetry: the true vehicle state, the link as the plant sees it, and its events.

Entities: /vehicle/state/{h_ft, V_fps, gamma_deg, alpha_deg, q_degps, theta_deg, beta, elevator_deg},
/vehicle/failsafe (0 normal, 1 hold, 2 trim), /fcs/timing/latency_us (measured here, on arrival),
/link/plant/{rx_rate_hz, tx_rate_hz, resends, late_commands, rejects/<reason>}.
The plant also sends the run's dashboard (blueprint), built from both processes' schemas.
"""
from __future__ import annotations

import time

from fcs.icd import reasons as R
from fcs.icd.dashboard import RUN_PANELS
from fcs.app.telemetry import REJECT_CHANNELS, RejectReporter, fcs_schema, register_reject_events
from fcs.runtime.telemetry.blueprint import build_blueprint
from fcs.runtime.telemetry.events import default_event_table
from fcs.runtime.telemetry.recorder import TelemetryRecorder
from fcs.runtime.telemetry.schema import TelemetrySchema

EV_FAILSAFE_HOLD = 60     # value: command silence [ms]
EV_FAILSAFE_TRIM = 61
EV_FAILSAFE_CLEAR = 62
EV_FCS_CONNECTED = 63
EV_DIVERGED = 64          # value: time [s]
EV_PLANT_REJECT_BASE = 70  # + reason code; value: new rejects

_BLUE, _GREEN, _ORANGE, _RED, _GREY = ((90, 140, 255), (80, 200, 120), (255, 165, 60), (230, 70, 70),
                                       (170, 170, 170))
DEG = 57.29577951308232


def plant_schema() -> TelemetrySchema:
    rows = [
        ("/vehicle/state/h_ft", "h true", _BLUE, "ft"),
        ("/vehicle/state/V_fps", "V true", _BLUE, "ft/s"),
        ("/vehicle/state/gamma_deg", "gamma true", _BLUE, "deg"),
        ("/vehicle/state/alpha_deg", "alpha true", _BLUE, "deg"),
        ("/vehicle/state/q_degps", "q true", _BLUE, "deg/s"),
        ("/vehicle/state/theta_deg", "theta true", _BLUE, "deg"),
        ("/vehicle/state/beta", "throttle (engine)", _BLUE, ""),
        ("/vehicle/state/elevator_deg", "elevator applied", _BLUE, "deg"),
        ("/vehicle/failsafe", "plant failsafe", _RED, ""),
        ("/fcs/timing/latency_us", "sensor-to-actuator latency", (180, 110, 230), "us"),
        ("/link/plant/rx_rate_hz", "plant rx", _ORANGE, "Hz"),
        ("/link/plant/tx_rate_hz", "plant tx", _GREEN, "Hz"),
        ("/link/plant/resends", "plant resends", _GREY, "count"),
        ("/link/plant/late_commands", "late commands", _ORANGE, "count"),
    ]
    rows += [(f"/link/plant/rejects/{n}", f"plant rejects {n}", _RED, "count") for n in REJECT_CHANNELS]
    return TelemetrySchema.from_tuples(rows)


def observer_error_schema() -> TelemetrySchema:
    """Truth - estimate, computed after the run from both processes' histories (sim_bridge.tools.cli.telemetry_args)."""
    return TelemetrySchema.from_tuples([
        ("/observer_error/gamma_deg", "gamma truth - estimate", (180, 110, 230), "deg"),
        ("/observer_error/alpha_deg", "alpha truth - estimate", _ORANGE, "deg"),
    ])


def plant_event_table():
    t = default_event_table()
    t.register(EV_FAILSAFE_HOLD, "ERROR", "plant failsafe: no valid command for {value:.1f} ms, holding the last one")
    t.register(EV_FAILSAFE_TRIM, "ERROR", "plant failsafe: commanding trim throttle and trim elevator")
    t.register(EV_FAILSAFE_CLEAR, "INFO", "plant failsafe cleared: valid commands again")
    t.register(EV_FCS_CONNECTED, "INFO", "plant: flight computer connected")
    t.register(EV_DIVERGED, "ERROR", "plant: vehicle left the envelope at t = {value:.3f} s")
    register_reject_events(t, EV_PLANT_REJECT_BASE, "plant")
    return t


class PlantTelemetry:
    def __init__(self, app, sinks, recording_id: str, rate_hz: float) -> None:
        self.app = app
        self.schema = plant_schema()
        nn = app.sc.fcs.estimator == "smo-nn"
        blueprint = build_blueprint(self.schema, fcs_schema(nn), observer_error_schema(), panels=RUN_PANELS)
        self.rec = TelemetryRecorder("hsv-hil", recording_id, self.schema, sinks, telemetry_rate_hz=rate_hz,
                                     event_table=plant_event_table(), blueprint=blueprint,
                                     drain_period_s=0.2,  # 2 % of a core instead of 9 %; live view 0.2 s behind
                                     recording_name=f"{app.sc.name} ({app.opts.mode})")
        self.row = self.schema.new_row()
        self._codes = tuple(R.REASON_NAMES.index(n) for n in REJECT_CHANNELS)
        self._rejects = RejectReporter(app.rx.counts, EV_PLANT_REJECT_BASE, self.event)
        self._rx_prev = self._tx_prev = 0
        self._t_prev_ns = 0
        self.last_latency_ns = 0

    def start(self) -> None:
        self.rec.start()

    def event(self, code: int, value: float = 0.0) -> None:
        self.rec.push_event(code, value, self.app.plant.t_us * 1000, time.time_ns())

    def sample(self) -> None:
        """One row of the plant's state at its present step (called once per step; decimated)."""
        app = self.app
        t_sim_ns = app.plant.t_us * 1000
        if not self.rec.due(t_sim_ns):
            return
        x, r = app.plant.integ.x, self.row
        r[0] = x[1]
        r[1] = x[0]
        r[2] = x[2] * DEG
        r[3] = x[3] * DEG
        r[4] = x[4] * DEG
        r[5] = (x[2] + x[3]) * DEG
        r[6] = x[5]
        r[7] = app.plant.elevator_rad * DEG
        r[8] = app.failsafe.state
        r[9] = app.last_latency_ns / 1000.0
        dt_s = (t_sim_ns - self._t_prev_ns) / 1e9 if self._t_prev_ns else 0.0
        ep = app.ep
        r[10] = (ep.datagrams_in - self._rx_prev) / dt_s if dt_s > 0 else 0.0
        r[11] = (ep.datagrams_out - self._tx_prev) / dt_s if dt_s > 0 else 0.0
        self._rx_prev, self._tx_prev, self._t_prev_ns = ep.datagrams_in, ep.datagrams_out, t_sim_ns
        r[12] = app.resends
        r[13] = app.late_commands
        counts = app.rx.counts
        i = 14
        for code in self._codes:
            r[i] = counts[code]
            i += 1
        self.rec.push(t_sim_ns, time.time_ns(), r)

    def report_rejects(self) -> None:
        self._rejects.report()

    def close(self) -> dict:
        return self.rec.close()
