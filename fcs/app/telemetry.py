"""The flight computer's telemetry: what it logs to rerun, and its events.

Entities (units in the names; style logged once as static by the recorder):
  /fcs/estimate/{gamma_deg, alpha_deg, h_ft, q_degps}      estimates the controllers used
  /fcs/cmd/{h_cmd_ft, h_filtered_ft, V_cmd_fps, V_filtered_fps, gamma_demand_deg, elevator_deg, throttle}
  /fcs/dsc/{S1, S2, S3, z2, z3}                            surface errors (30), (39), (43), filters (38), (42)
  /fcs/nn/{gf1, g1, gf3, g3[, qc, gammac]}                 weight norms |theta| of every network
  /fcs/timing/{period_error_us, compute_us, overruns, late_samples}
  /fcs/mode/safe                                           1 in safe mode (sensor loss)
  /link/fcs/{rx_rate_hz, tx_rate_hz, rejects/<reason>}     datagram rates, cumulative rejects
The `telemetry` task (its own row of the task table, 100 Hz by default) fills one preallocated
row and pushes it into the recorder's ring: no allocation, no rerun call on the loop thread.
"""
from __future__ import annotations

import time

from fcs.icd import reasons as R
from fcs.runtime.telemetry.events import EventTable, default_event_table
from fcs.runtime.telemetry.recorder import TelemetryRecorder
from fcs.runtime.telemetry.schema import TelemetrySchema

EV_SAFE_MODE_ON = 10      # value: sensor silence when entered [ms]
EV_SAFE_MODE_OFF = 11     # value: step at which samples came back
EV_TASK_OVERRUN = 12      # value: compute [us] (already throttled by the executive)
EV_SLIP = 13              # value: ticks skipped
EV_ALT_STEP = 14          # value: altitude command step [ft]
EV_SPEED_STEP = 15        # value: speed command step [ft/s]
EV_ESTIMATOR_RESET = 16   # value: resets so far (the UKF's covariance went bad; re-initialised)
EV_FCS_REJECT_BASE = 40   # + reason code; value: new rejects of that reason since the last report

REJECT_CHANNELS = ("bad_crc", "unsigned", "bad_signature", "replay", "wrong_system", "non_finite",
                   "out_of_range", "stale_step", "duplicate", "truncated", "not_mavlink", "unknown_msgid")

_ORANGE, _RED, _GREEN, _BLUE, _PURPLE, _GREY = ((255, 165, 60), (230, 70, 70), (80, 200, 120),
                                               (90, 140, 255), (180, 110, 230), (170, 170, 170))


def register_reject_events(table: EventTable, base: int, side: str) -> None:
    """One WARN event code per reject reason (base + reason code): '<side> link: N datagrams rejected (reason)'."""
    for code, name in enumerate(R.REASON_NAMES):
        if code >= R.FIRST_REJECT:
            table.register(base + code, "WARN", f"{side} link: {{ivalue}} datagrams rejected ({name})")


class RejectReporter:
    """Turns growing reject counters (by reason) into events, at the caller's rate (off the 1 kHz path)."""

    def __init__(self, counts, base: int, event) -> None:
        self.counts, self.base, self.event = counts, base, event
        self.seen = [0] * R.N_REASONS

    def report(self) -> None:
        counts, seen = self.counts, self.seen
        for code in range(R.FIRST_REJECT, R.N_REASONS):
            n = int(counts[code])
            if n != seen[code]:
                self.event(self.base + code, n - seen[code])
                seen[code] = n


def fcs_event_table() -> EventTable:
    t = default_event_table()
    t.register(EV_SAFE_MODE_ON, "ERROR", "fcs: safe mode ON: no valid sensor sample for {value:.1f} ms "
                                         "(commands held, adaptation and integrators frozen)")
    t.register(EV_SAFE_MODE_OFF, "INFO", "fcs: safe mode off at step {ivalue}: observer re-seeded")
    t.register(EV_TASK_OVERRUN, "WARN", "fcs: control task overran its budget: {value:.0f} us")
    t.register(EV_SLIP, "WARN", "fcs: cycle slip, {ivalue} ticks skipped")
    t.register(EV_ALT_STEP, "INFO", "scenario: altitude command step {value:+.0f} ft")
    t.register(EV_SPEED_STEP, "INFO", "scenario: speed command step {value:+.0f} ft/s")
    t.register(EV_ESTIMATOR_RESET, "ERROR", "fcs: estimator covariance non-finite or not positive definite: "
                                            "re-initialised from the measurements (reset {ivalue})")
    register_reject_events(t, EV_FCS_REJECT_BASE, "fcs")
    return t


def fcs_schema(nn_observer: bool) -> TelemetrySchema:
    rows = [
        ("/fcs/estimate/gamma_deg", "gamma estimate", _ORANGE, "deg"),
        ("/fcs/estimate/alpha_deg", "alpha estimate", _ORANGE, "deg"),
        ("/fcs/estimate/h_ft", "h estimate", _ORANGE, "ft"),
        ("/fcs/estimate/q_degps", "q estimate", _ORANGE, "deg/s"),
        ("/fcs/cmd/h_cmd_ft", "h command", _RED, "ft"),
        ("/fcs/cmd/h_filtered_ft", "h_d filtered", _GREEN, "ft"),
        ("/fcs/cmd/V_cmd_fps", "V command", _RED, "ft/s"),
        ("/fcs/cmd/V_filtered_fps", "V_d filtered", _GREEN, "ft/s"),
        ("/fcs/cmd/gamma_demand_deg", "gamma demand (24)", _RED, "deg"),
        ("/fcs/cmd/elevator_deg", "elevator command", _RED, "deg"),
        ("/fcs/cmd/throttle", "throttle command", _RED, ""),
    ]
    rows += [(f"/fcs/dsc/{n}", n, c, u) for n, c, u in
             zip(("S1", "S2", "S3", "z2", "z3"), (_RED, _GREEN, _BLUE, _ORANGE, _PURPLE),
                 ("rad", "rad", "rad/s", "rad", "rad/s"))]
    nets = ("gf1", "g1", "gf3", "g3") + (("qc", "gammac") if nn_observer else ())
    rows += [(f"/fcs/nn/{n}", f"|theta {n}|", c, "") for n, c in
             zip(nets, (_RED, _GREEN, _BLUE, _ORANGE, _PURPLE, _GREY))]
    rows += [
        ("/fcs/timing/period_error_us", "fcs period error", _ORANGE, "us"),
        ("/fcs/timing/compute_us", "fcs control compute", _BLUE, "us"),
        ("/fcs/timing/overruns", "fcs overruns", _RED, "count"),
        ("/fcs/timing/late_samples", "late samples", _PURPLE, "count"),
        ("/fcs/mode/safe", "safe mode", _RED, ""),
        ("/link/fcs/rx_rate_hz", "fcs rx", _GREEN, "Hz"),
        ("/link/fcs/tx_rate_hz", "fcs tx", _BLUE, "Hz"),
    ]
    rows += [(f"/link/fcs/rejects/{n}", f"fcs rejects {n}", _RED, "count") for n in REJECT_CHANNELS]
    rows.append(("/link/fcs/rejects/foreign_source", "fcs rejects foreign_source", _RED, "count"))
    return TelemetrySchema.from_tuples(rows)


class FcsTelemetry:
    """Owns the recorder of the fcs process and fills its rows from the app's state."""

    def __init__(self, app, sinks, recording_id: str, rate_hz: float, blueprint) -> None:
        self.app = app
        nn = app.m.fcs.estimator == "smo-nn"
        self.schema = fcs_schema(nn)
        if blueprint is True:
            from fcs.icd.dashboard import RUN_PANELS
            from fcs.runtime.telemetry.blueprint import build_blueprint
            blueprint = build_blueprint(self.schema, panels=RUN_PANELS)
        self.rec = TelemetryRecorder("hsv-hil", recording_id, self.schema, sinks, telemetry_rate_hz=rate_hz,
                                     event_table=fcs_event_table(), blueprint=blueprint,
                                     drain_period_s=0.2,  # 2 % of a core instead of 9 %; live view 0.2 s behind
                                     recording_name=f"{app.m.name} ({app.opts.mode})")
        self.row = self.schema.new_row()
        self._observer = getattr(app.fc.estimator, "obs", None)  # an SMO's h^, q^
        self.nets = tuple(list(app.fc.dsc.networks().values()) + list(app.fc.estimator.networks().values()))
        self._reject_codes = tuple(R.REASON_NAMES.index(n) for n in REJECT_CHANNELS)
        self._rejects = RejectReporter(app.rx.counts, EV_FCS_REJECT_BASE, self.event)
        steps = [(t, EV_ALT_STEP, dh) for t, dh in app.m.schedule.altitude_steps]
        steps += [(t, EV_SPEED_STEP, dV) for t, dV in app.m.schedule.speed_steps]
        self._steps = sorted(steps)
        self._next_step = 0

    def start(self) -> None:
        self.rec.start()

    def event(self, code: int, value: float) -> None:
        s = self.app.sample
        self.rec.push_event(code, value, s.t_us * 1000, time.time_ns())

    def task(self, tick: int, now_ns: int) -> None:
        """The telemetry task: one row of the last control cycle into the ring."""
        app = self.app
        s = app.sample
        t_sim_ns = s.t_us * 1000
        while self._next_step < len(self._steps) and self._steps[self._next_step][0] <= s.t_us * 1e-6:
            _, code, size = self._steps[self._next_step]
            self.event(code, size)
            self._next_step += 1
        if not self.rec.due(t_sim_ns):
            return
        fc, est, dsc, r = app.fc, app.fc.est, app.fc.dsc, self.row
        deg = 57.29577951308232
        r[0] = est.gamma_rad * deg
        r[1] = est.alpha_rad * deg
        obs = self._observer
        r[2] = obs.h_hat if obs is not None else est.h_ft
        r[3] = (obs.q_hat if obs is not None else est.q_radps) * deg
        r[4] = fc.h_cmd_ft
        r[5] = fc.h_d_ft
        r[6] = fc.V_cmd_fps
        r[7] = fc.V_d_fps
        r[8] = fc.gamma_d_rad * deg
        r[9] = fc.cmd.elevator_rad * deg
        r[10] = fc.cmd.throttle
        r[11] = dsc.S1
        r[12] = dsc.S2
        r[13] = dsc.S3
        r[14] = dsc.z2
        r[15] = dsc.z3
        i = 16
        for net in self.nets:
            r[i] = net.weight_norm()
            i += 1
        perf = app.exec.perf
        r[i] = app.last_period_error_ns / 1000.0
        r[i + 1] = app.last_compute_ns / 1000.0
        r[i + 2] = perf.task_overruns_total
        r[i + 3] = perf.counter(7)
        r[i + 4] = 1.0 if fc.safe_mode else 0.0
        r[i + 5] = app.rx_rate_hz
        r[i + 6] = app.tx_rate_hz
        i += 7
        counts = app.rx.counts
        for code in self._reject_codes:
            r[i] = counts[code]
            i += 1
        r[i] = app.ep.foreign_in
        self.rec.push(t_sim_ns, time.time_ns(), r)

    def report_rejects(self) -> None:
        """Events for new rejects since the last call (the 10 Hz link task calls it)."""
        self._rejects.report()

    def close(self) -> dict:
        return self.rec.close()

