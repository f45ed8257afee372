"""Standard MAVLink messages both processes send (off the hot path, 1-10 Hz).

HEARTBEAT: a fixed-wing vehicle with a generic autopilot in HIL mode, so a stock ground station
(QGroundControl, MAVProxy) shows it; system_status ACTIVE, or CRITICAL in a failsafe / safe mode.
TIMESYNC: the MAVLink time-synchronisation request/response (tc1 = 0 asks, the peer answers with
its own time in tc1 and echoes ts1); both processes run on the same CLOCK_MONOTONIC, so the offset
should be near zero and the exchange measures the link's round trip.
"""
from __future__ import annotations

from dataclasses import dataclass

CUSTOM_MODE_NORMAL = 0
CUSTOM_MODE_SAFE = 1


def heartbeat(dialect, critical: bool = False, custom_mode: int = CUSTOM_MODE_NORMAL):
    d = dialect
    base = d.MAV_MODE_FLAG_HIL_ENABLED | d.MAV_MODE_FLAG_AUTO_ENABLED | d.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    status = d.MAV_STATE_CRITICAL if critical else d.MAV_STATE_ACTIVE
    return d.MAVLink_heartbeat_message(d.MAV_TYPE_FIXED_WING, d.MAV_AUTOPILOT_GENERIC, base,
                                       custom_mode, status, 3)


def timesync_request(dialect, now_ns: int):
    return dialect.MAVLink_timesync_message(0, now_ns)


def timesync_reply(dialect, request, now_ns: int):
    return dialect.MAVLink_timesync_message(now_ns, request.ts1)


@dataclass
class TimesyncStats:
    """Round trip and clock offset from TIMESYNC exchanges [ns]."""

    exchanges: int = 0
    last_rtt_ns: int = 0
    min_rtt_ns: int = 0
    max_rtt_ns: int = 0
    last_offset_ns: int = 0

    def on_reply(self, reply, now_ns: int) -> None:
        """Our request's ts1 came back with the peer's time tc1."""
        if reply.tc1 == 0 or reply.ts1 <= 0 or reply.ts1 > now_ns:
            return
        rtt = now_ns - reply.ts1
        self.exchanges += 1
        self.last_rtt_ns = rtt
        self.min_rtt_ns = rtt if self.exchanges == 1 else min(self.min_rtt_ns, rtt)
        self.max_rtt_ns = max(self.max_rtt_ns, rtt)
        self.last_offset_ns = reply.tc1 - (reply.ts1 + rtt // 2)

    def summary(self) -> dict:
        return {"exchanges": self.exchanges, "last_rtt_us": self.last_rtt_ns / 1e3,
                "min_rtt_us": self.min_rtt_ns / 1e3, "max_rtt_us": self.max_rtt_ns / 1e3,
                "last_offset_us": self.last_offset_ns / 1e3}
