"""The flight computer's telemetry: its channels (fcs.icd.telemetry) filled by name, and its events.

The `telemetry` task (its own row of the node's task table, 100 Hz by default) fills one
preallocated row from the law's signals record, the networks' weight norms, the node's status and
the link's reject counters, each column found by name when the telemetry is built, and pushes it
into the recorder's ring: no rerun call on the loop thread. Scenario steps become events.
"""
from __future__ import annotations

import operator
import time

import numpy as np

from fcs.app import node as N
from fcs.app import standby as SB
from fcs.icd import telemetry as T
from fcs.icd.link_events import RejectReporter, process_event_table
from fcs.law.signals import FcsSignals
from fcs.runtime.event_ids import FCS_LINK, FCS_SCENARIO
from fcs.runtime.executive.events import EV_SLIP, EV_TASK_OVERRUN
from fcs.runtime.telemetry.events import EventTable
from fcs.runtime.telemetry.recorder import TelemetryRecorder

EV_ALT_STEP = FCS_SCENARIO.code(0)     # value: altitude command step [ft]
EV_SPEED_STEP = FCS_SCENARIO.code(1)   # value: speed command step [ft/s]

# What each code of the fcs means: (code, level, format); the link's are fcs.icd.link_events'.
FCS_EVENTS = (
    (N.EV_SAFE_MODE_ON, "ERROR", "fcs: safe mode ON: no valid sensor sample for {value:.1f} ms "
                                 "(commands held, adaptation and integrators frozen)"),
    (N.EV_SAFE_MODE_OFF, "INFO", "fcs: safe mode off at step {ivalue}: observer re-seeded"),
    (EV_TASK_OVERRUN, "WARN", "fcs: a task overran its budget: {value:.0f} us"),
    *((code, "WARN", f"fcs: {name} task overran its budget: {{value:.0f}} us")
      for name, code in N.TASK_OVERRUN_EVENTS.items()),
    (EV_SLIP, "WARN", "fcs: cycle slip, {ivalue} ticks skipped"),
    (N.EV_STALL, "ERROR", "fcs: stalled for {value:.0f} ms (a cycle started that late): safe mode, "
                          "nothing computed from the old state is sent"),
    (N.EV_STALE_SAMPLE, "ERROR", "fcs: sensor sample {value:.0f} ms old for its tick: not used, safe mode"),
    (EV_ALT_STEP, "INFO", "scenario: altitude command step {value:+.0f} ft"),
    (EV_SPEED_STEP, "INFO", "scenario: speed command step {value:+.0f} ft/s"),
    (N.EV_ESTIMATOR_RESET, "ERROR", "fcs: estimator covariance non-finite or not positive definite: "
                                    "re-initialised from the measurements (reset {ivalue})"),
    (SB.EV_LANE_ACTIVE, "WARN", "fcs: this lane is now the active one (plant's sample {ivalue})"),
    (SB.EV_LANE_STANDBY, "WARN", "fcs: this lane is now the standby, its commands withheld (sample {ivalue})"),
)


def fcs_event_table() -> EventTable:
    """The fcs process's table: the defaults, the node's, its lane's, the scenario's and its link's events."""
    return process_event_table(FCS_EVENTS, FCS_LINK, "fcs")


def network_names(fc) -> tuple[str, ...]:
    """The networks whose weight norms the fcs logs: the DSC's, then the estimator's."""
    return tuple(fc.dsc.networks()) + tuple(fc.estimator.networks())


DRAIN_START_TIMEOUT_S = 12.0   # [s] the drain process's start-up, at most (see FcsTelemetry.__init__)


class FcsTelemetry:
    """Owns the recorder of the fcs process and fills its rows from the node, by name."""

    def __init__(self, node, sinks, recording_id: str, rate_hz: float, blueprint: bool, recording_name: str) -> None:
        self.node = node
        fc = node.fc
        names = network_names(fc)
        self.schema = T.fcs_schema(names)
        bp = T.run_blueprint(names) if blueprint else False
        self.rec = TelemetryRecorder("hsv-hil", recording_id, self.schema, sinks, telemetry_rate_hz=rate_hz,
                                     event_table=fcs_event_table(), blueprint=bp,
                                     drain_period_s=0.2,  # 2 % of a core instead of 9 %; live view 0.2 s behind
                                     recording_name=recording_name)
        # The plant gives up on a flight computer silent for its connect timeout (30 s from its own start),
        # and ours waits for the drain before its loop: a drain that does not start (nice 19, both cores
        # busy) must cost the recording, not the flight.
        self.rec.start_timeout_s = DRAIN_START_TIMEOUT_S
        self.row = self.schema.new_row()
        sig_names = FcsSignals.check_names(c[4] for c in T.FCS_SIGNAL_CHANNELS)
        self._signals = operator.attrgetter(*sig_names)
        self._scale = np.array([c[5] for c in T.FCS_SIGNAL_CHANNELS])
        nets = {**fc.dsc.networks(), **fc.estimator.networks()}
        self._nets = tuple(nets[n] for n in names)
        status_names = tuple(c[4] for c in T.FCS_STATUS_CHANNELS)
        self._status = operator.attrgetter(*status_names)
        n_sig, n_net, n_st = len(sig_names), len(names), len(status_names)
        self._v_sig = self.row[:n_sig]
        self._v_st = self.row[n_sig + n_net:n_sig + n_net + n_st]
        self._v_rej = self.row[n_sig + n_net + n_st:]
        self._i_net = n_sig
        self._rejects = RejectReporter(node.link.counts, FCS_LINK, self.event)
        steps = [(t, EV_ALT_STEP, dh) for t, dh in node.m.schedule.altitude_steps]
        steps += [(t, EV_SPEED_STEP, dV) for t, dV in node.m.schedule.speed_steps]
        self._steps = sorted(steps)
        self._next_step = 0

    def start(self) -> None:
        self._status(self.node.status)   # a missing status field fails here, at start-up, not in the loop
        self.rec.start()

    def event(self, code: int, value: float) -> None:
        self.rec.push_event(code, value, self.node.link.sample.t_us * 1000, time.time_ns())

    def task(self, tick: int, now_ns: int) -> None:
        """The telemetry task: one row of the last control cycle into the ring."""
        node = self.node
        t_us = node.link.sample.t_us
        steps = self._steps
        while self._next_step < len(steps) and steps[self._next_step][0] <= t_us * 1e-6:
            _, code, size = steps[self._next_step]
            self.event(code, size)
            self._next_step += 1
        t_sim_ns = t_us * 1000
        if not self.rec.due(t_sim_ns):
            return
        r = self.row
        self._v_sig[:] = self._signals(node.fc.signals)
        np.multiply(self._v_sig, self._scale, out=self._v_sig)
        i = self._i_net
        for net in self._nets:
            r[i] = net.weight_norm()
            i += 1
        self._v_st[:] = self._status(node.status)
        T.fill_rejects(self._v_rej, node.link.counts)
        self.rec.push(t_sim_ns, time.time_ns(), r)

    def report_rejects(self) -> None:
        """Events for new rejects since the last call (the 10 Hz link task calls it)."""
        self._rejects.report()

    def close(self) -> dict:
        return self.rec.close()
