"""Standard MAVLink messages both processes send (off the hot path, 1-10 Hz).

HEARTBEAT: a fixed-wing vehicle with a generic autopilot in HIL mode, so a stock ground station
(QGroundControl, MAVProxy) shows it; system_status ACTIVE, or CRITICAL in a failsafe / safe mode.
TIMESYNC: the MAVLink time-synchronisation request/response (tc1 = 0 asks, the peer answers with
its own time in tc1 and echoes ts1). Both sides answer with tc1 = the kernel's arrival time of the
request on their CLOCK_MONOTONIC (not the time they got round to it), so tc1 - ts1 bounds the clock
offset from above whatever the answering process waited (fcs.icd.clock_sync); the two processes may
run on two machines with two clocks.
"""
from __future__ import annotations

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


def timesync_reply(dialect, request, arrival_ns: int):
    """The answer to `request`: tc1 = when it arrived here [ns, own CLOCK_MONOTONIC], ts1 echoed."""
    return dialect.MAVLink_timesync_message(arrival_ns, request.ts1)
