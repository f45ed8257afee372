"""The ground-station port's sending side: its streams, spread over the period, at most TX_PER_CALL frames
per plant step.

Per call, in this order until the budget is spent: the HEARTBEATs after a mode change, queued
STATUSTEXTs (events.py), queued answers (requests.py), then the next due stream: HEARTBEAT of
the vehicle and (if the plant heard one within 3 s) the flight computer's, SYS_STATUS at 1 Hz, ATTITUDE,
VFR_HUD, LOCAL_POSITION_NED, ALTITUDE, GLOBAL_POSITION_INT at the stream rate. Each component is its
own stream with its own sequence numbers (frames.GcsStream). Every frame sent goes to the .tlog.
"""
from __future__ import annotations

import os

from sim_bridge.app.gcs.frames import GcsStream
from sim_bridge.app.gcs.status import GCS_SYSTEM_ID, FCS_COMPONENT_ID, VEHICLE_COMPONENT_ID, VehicleStatus
from sim_bridge.app.gcs.vehicle_messages import VehicleMessages

TX_PER_CALL = 3
HEARTBEATS, SYS_STATUS = "heartbeats", "sys_status"   # the two streams that are not one message maker
FCS_HEARTBEAT_FRESH_NS = 3_000_000_000


class GcsTransmitter:
    def __init__(self, dialect, ep, msgs: VehicleMessages, key: bytes | None, clock, rate_hz: int, tlog,
                 clock_ns) -> None:
        self.ep = ep
        self.msgs = msgs
        self.tlog = tlog
        self._now = clock_ns
        self.vehicle = GcsStream(dialect, GCS_SYSTEM_ID, VEHICLE_COMPONENT_ID, key, clock)
        self.fcs = GcsStream(dialect, GCS_SYSTEM_ID, FCS_COMPONENT_ID, key, clock)
        self.by_type: dict[str, int] = {}
        self.param_values_sent = 0
        self._load_prev = (0.0, 0)
        self._link_prev = (0, 0)
        self._rx_rejected = lambda: 0
        period = 1_000_000_000 // max(1, int(rate_hz))
        m = msgs
        streams = [(1_000_000_000, HEARTBEATS), (1_000_000_000, SYS_STATUS),
                   (period, m.attitude), (period, m.vfr_hud), (period, m.local_position_ned),
                   (period, m.altitude), (period, m.global_position_int)]
        # spread the streams over the period so that one call sends at most one of them
        self._streams = [[p, i * period // len(streams), fn] for i, (p, fn) in enumerate(streams)]

    def start(self, now_ns: int, rx_rejected) -> None:
        """The first call of the run: the streams' phases from now; rx_rejected() for SYS_STATUS."""
        self._load_prev = (_cpu_s(), now_ns)
        self._rx_rejected = rx_rejected
        for st in self._streams:
            st[1] += now_ns

    def send(self, stream: GcsStream, msg, dest) -> None:
        frame = stream.encode(msg)
        name = msg.msgname
        self.by_type[name] = self.by_type.get(name, 0) + 1
        self.ep.send_to(frame, dest)
        if self.tlog is not None:
            self.tlog.append(frame)
        if name == "PARAM_VALUE":
            self.param_values_sent += 1

    def heartbeats(self, s: VehicleStatus, mode: int, now_ns: int) -> None:
        """The vehicle's HEARTBEAT, then the flight computer's (if it sent one within 3 s): in this
        order, so that a ground station locks onto component 1 as the autopilot (MAVProxy takes the
        first HEARTBEAT it sees)."""
        self.send(self.vehicle, self.msgs.heartbeat(mode), self.ep.peer)
        if s.fcs_heartbeat_ns and now_ns - s.fcs_heartbeat_ns < FCS_HEARTBEAT_FRESH_NS:
            self.send(self.fcs, self.msgs.fcs_heartbeat(s.fcs_mode), self.ep.peer)

    def _sys_status(self, s, mode: int):
        now = self._now()
        cpu = _cpu_s()
        load = 1000.0 * (cpu - self._load_prev[0]) / max(1e-9, (now - self._load_prev[1]) * 1e-9)
        self._load_prev = (cpu, now)
        rejected = int(s.link_counts[2:].sum()) if s.link_counts is not None else 0
        d_in = s.link_datagrams_in - self._link_prev[0]
        d_rej = rejected - self._link_prev[1]
        self._link_prev = (s.link_datagrams_in, rejected)
        drop = 10000.0 * d_rej / d_in if d_in > 0 else 0.0
        return self.msgs.sys_status(s, mode, int(load), int(drop), rejected, self._rx_rejected())

    def transmit(self, s: VehicleStatus, events, requests, now_ns: int) -> None:
        """At most TX_PER_CALL frames: mode-change HEARTBEATs, STATUSTEXTs, answers, the next stream."""
        budget = TX_PER_CALL
        if events.heartbeat_due:
            events.heartbeat_due = False
            self._streams[0][1] = now_ns + self._streams[0][0]
            self.heartbeats(s, events.mode, now_ns)
            budget -= 1
        while budget > 0 and events.texts:
            self.send(self.vehicle, events.texts.popleft(), self.ep.peer)
            budget -= 1
        while budget > 0 and (job := requests.next_answer()) is not None:
            self.send(self.vehicle, *job)
            budget -= 1
        if budget > 0:
            self._next_stream(s, events.mode, now_ns)

    def _next_stream(self, s: VehicleStatus, mode: int, now_ns: int) -> None:
        for st in self._streams:
            if now_ns >= st[1]:
                period = st[0]
                st[1] = st[1] + period if now_ns - st[1] < period else now_ns + period
                if st[2] is HEARTBEATS:
                    self.heartbeats(s, mode, now_ns)
                elif st[2] is SYS_STATUS:
                    self.send(self.vehicle, self._sys_status(s, mode), self.ep.peer)
                else:
                    self.send(self.vehicle, st[2](s), self.ep.peer)
                return

    def summary(self) -> dict:
        return {"frames": sum(self.by_type.values()), "by_type": dict(sorted(self.by_type.items())),
                "streams": {f"{GCS_SYSTEM_ID}:{VEHICLE_COMPONENT_ID}": self.vehicle.frames,
                            f"{GCS_SYSTEM_ID}:{FCS_COMPONENT_ID}": self.fcs.frames},
                "send_errors": self.ep.send_errors}


def _cpu_s() -> float:
    t = os.times()
    return t.user + t.system
