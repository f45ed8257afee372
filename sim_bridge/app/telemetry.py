"""The plant's telemetry: the true vehicle and its link (fcs.icd.telemetry channels, by name), and events.

The `telemetry` task of the plant's node fills one preallocated row from the node's status record and
the link's reject counters, each column found by name when the telemetry is built. The run's dashboard
is sent by the flight computer (it knows both sides' channels); `--telemetry` of a plant run alone
gets the plant's own.
"""
from __future__ import annotations

import operator
import time

import numpy as np

from fcs.icd import telemetry as T
from fcs.icd.link_events import RejectReporter, process_event_table
from fcs.runtime.event_ids import PLANT_LINK
from fcs.runtime.telemetry.events import EventTable
from fcs.runtime.telemetry.recorder import TelemetryRecorder
from sim_bridge.app import lane_links as L
from sim_bridge.app import node as N

# What each code of the plant means: (code, level, format); the link's are fcs.icd.link_events'.
PLANT_EVENTS = (
    (N.EV_FAILSAFE_HOLD, "ERROR", "plant failsafe: no valid command for {value:.1f} ms, holding the last one"),
    (N.EV_FAILSAFE_TRIM, "ERROR", "plant failsafe: commanding trim throttle and trim elevator"),
    (N.EV_FAILSAFE_CLEAR, "INFO", "plant failsafe cleared: valid commands again"),
    (N.EV_FCS_CONNECTED, "INFO", "plant: flight computer connected"),
    (N.EV_DIVERGED, "ERROR", "plant: vehicle left the envelope at t = {value:.3f} s"),
    (L.EV_LANE_TO_A, "ERROR", "plant: lane switch-over to lane A: lane B silent for {value:.1f} ms"),
    (L.EV_LANE_TO_B, "ERROR", "plant: lane switch-over to lane B (standby): lane A silent for {value:.1f} ms"),
    (L.EV_LANE_REFUSED, "WARN", "plant: a command of lane {ivalue} (0 A, 1 B) refused: not the active lane"),
)


def plant_event_table() -> EventTable:
    """The plant process's table: the defaults, the node's, its lanes' and its link's events."""
    return process_event_table(PLANT_EVENTS, PLANT_LINK, "plant")


class PlantTelemetry:
    def __init__(self, node, sinks, recording_id: str, rate_hz: float, recording_name: str) -> None:
        self.node = node
        self.schema = T.plant_schema()
        self.rec = TelemetryRecorder("hsv-hil", recording_id, self.schema, sinks, telemetry_rate_hz=rate_hz,
                                     event_table=plant_event_table(), blueprint=False,
                                     drain_period_s=0.2,  # 2 % of a core instead of 9 %; live view 0.2 s behind
                                     recording_name=recording_name)
        self.row = self.schema.new_row()
        self._status = operator.attrgetter(*(c[4] for c in T.PLANT_STATUS_CHANNELS))
        n_st = len(T.PLANT_STATUS_CHANNELS)
        self._v_st, self._v_rej = self.row[:n_st], self.row[n_st:]
        self._rejects = RejectReporter(node.link.counts, PLANT_LINK, self.event)

    def start(self) -> None:
        self._status(self.node.status)   # a missing status field fails here, at start-up, not in the loop
        self.rec.start()

    def event(self, code: int, value: float = 0.0) -> None:
        self.rec.push_event(code, value, self.node.sim.t_us * 1000, time.time_ns())

    def task(self, tick: int, now_ns: int) -> None:
        """One row of the vehicle's state at its present step (none after the run's last sample)."""
        node = self.node
        if node.done:
            return
        t_sim_ns = node.sim.t_us * 1000
        if not self.rec.due(t_sim_ns):
            return
        self._v_st[:] = self._status(node.status)
        T.fill_rejects(self._v_rej, node.link.counts)
        self.rec.push(t_sim_ns, time.time_ns(), self.row)

    def report_rejects(self) -> None:
        self._rejects.report()

    def close(self) -> dict:
        return self.rec.close()
