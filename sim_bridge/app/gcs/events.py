"""What the ground-station port tells about the bench: changes of the vehicle's status -> STATUSTEXT events.

`track(s)` compares the plant's VehicleStatus (status.py) with what it saw last and queues one
STATUSTEXT per change (flight computer online / safe mode on and off / restarted, plant failsafe hold /
trim / cleared, divergence), at most 32 waiting (more are counted as dropped); the vehicle's custom mode
it derives is `mode`, and `heartbeat_due` says a mode change wants a HEARTBEAT at once. The first
MAX_EVENTS_KEPT events also go into the port's summary.
"""
from __future__ import annotations

from collections import deque

from sim_bridge.app.gcs.status import (FAILSAFE_HOLD, FAILSAFE_NORMAL, FAILSAFE_TRIM, FCS_MODE_SAFE,
                                       FCS_MODE_UNKNOWN, VehicleStatus, vehicle_mode)
from sim_bridge.app.gcs.vehicle_messages import VehicleMessages

MAX_EVENTS_KEPT = 200
MAX_TEXTS_QUEUED = 32


class GcsEvents:
    def __init__(self, dialect, msgs: VehicleMessages) -> None:
        self.d = dialect
        self.msgs = msgs
        self.texts: deque = deque()   # STATUSTEXT messages waiting to be sent
        self.events: list[dict] = []
        self.events_dropped = 0
        self.mode = -1
        self.heartbeat_due = False
        self._failsafe = FAILSAFE_NORMAL
        self._fcs_mode = FCS_MODE_UNKNOWN
        self._restarts = 0
        self._diverged_told = False

    def event(self, s, severity: int, text: str) -> None:
        """Queue one STATUSTEXT (split as the message's length needs) and keep it for the summary."""
        if len(self.events) < MAX_EVENTS_KEPT:
            self.events.append({"t_s": round(s.t_us / 1e6, 3) if s is not None else None,
                                "severity": self.d.enums["MAV_SEVERITY"][severity].name[len("MAV_SEVERITY_"):],
                                "text": text})
        for msg in self.msgs.statustext(severity, text):
            if len(self.texts) < MAX_TEXTS_QUEUED:
                self.texts.append(msg)
            else:
                self.events_dropped += 1

    def track(self, s: VehicleStatus) -> None:
        """Events for what changed since the last call."""
        mode = vehicle_mode(s)
        if mode != self.mode:
            self.mode = mode
            self.heartbeat_due = True
        if s.failsafe != self._failsafe:
            self._failsafe_changed(s)
        if s.fcs_mode != self._fcs_mode:
            self._fcs_mode_changed(s)
        if s.fcs_restarts != self._restarts:
            self._restarts = s.fcs_restarts
            self.event(s, self.d.MAV_SEVERITY_NOTICE, "flight computer restarted (new address)")
        if s.diverged and not self._diverged_told:
            self._diverged_told = True
            self.event(s, self.d.MAV_SEVERITY_EMERGENCY, f"vehicle left the envelope: {s.diverged}")

    def _failsafe_changed(self, s: VehicleStatus) -> None:
        d = self.d
        if s.failsafe == FAILSAFE_HOLD:
            self.event(s, d.MAV_SEVERITY_WARNING, "plant failsafe HOLD: no valid command, last one held")
        elif s.failsafe == FAILSAFE_TRIM:
            self.event(s, d.MAV_SEVERITY_CRITICAL, "plant failsafe TRIM: trim throttle and elevator")
        else:
            self.event(s, d.MAV_SEVERITY_NOTICE, "plant failsafe cleared: commands back")
        self._failsafe = s.failsafe

    def _fcs_mode_changed(self, s: VehicleStatus) -> None:
        d = self.d
        if self._fcs_mode == FCS_MODE_UNKNOWN:
            self.event(s, d.MAV_SEVERITY_INFO, "flight computer online" +
                       (" in safe mode" if s.fcs_mode == FCS_MODE_SAFE else ""))
        elif s.fcs_mode == FCS_MODE_SAFE:
            self.event(s, d.MAV_SEVERITY_WARNING, "flight computer: safe mode on")
        else:
            self.event(s, d.MAV_SEVERITY_NOTICE, "flight computer: safe mode off")
        self._fcs_mode = s.fcs_mode
