"""What the ground-station port knows of the vehicle: a small typed record and the mode design.

The plant fills a `VehicleStatus` every cycle (plain attribute writes, nothing allocated) and
hands it to `GcsPort.service()`; the port builds every ground-station message from it and never
reads the plant's own attributes.

Vehicle mode on the ground-station port (HEARTBEAT of system 2, component 1). The bench is one
vehicle: the plant's command failsafe and the flight computer's mode combine into one custom mode,
the more severe first:

  custom_mode  name    when                                                      system_status
  0            NORMAL  flight computer normal, plant applying its commands         ACTIVE
  1            SAFE    flight computer in safe mode (its HEARTBEAT custom_mode 1)  CRITICAL
  2            HOLD    plant failsafe: no valid command for 50 ms, last one held   CRITICAL
  3            TRIM    plant failsafe: trim throttle and trim elevator             EMERGENCY
  4            ENDED   the run is over (last HEARTBEATs of a run)                  POWEROFF

HEARTBEAT: type MAV_TYPE_GENERIC, autopilot MAV_AUTOPILOT_GENERIC, base_mode CUSTOM_MODE_ENABLED |
HIL_ENABLED (| SAFETY_ARMED while flying). Why MAV_TYPE_GENERIC: pymavlink (and so MAVProxy)
names the modes of MAV_TYPE_FIXED_WING with ArduPlane's table (custom_mode 1 reads as CIRCLE);
MAV_TYPE_GENERIC has no built-in table, so stock pymavlink shows `Mode(0)`..`Mode(4)`, and after
`hsv dialect install` (which adds this table to pymavlink's documented extension file
~/.pymavlink/custom_mode_map.json) it shows NORMAL, SAFE, HOLD, TRIM, ENDED by name.
QGroundControl's generic firmware plugin shows `Custom:0x0`..`Custom:0x4` (it has no such file).
"""
from __future__ import annotations

MODE_NORMAL, MODE_SAFE, MODE_HOLD, MODE_TRIM, MODE_ENDED = 0, 1, 2, 3, 4
MODE_NAMES = ("NORMAL", "SAFE", "HOLD", "TRIM", "ENDED")
FCS_MODE_UNKNOWN, FCS_MODE_NORMAL, FCS_MODE_SAFE = -1, 0, 1  # as in fcs.icd.standard CUSTOM_MODE_*
FAILSAFE_NORMAL, FAILSAFE_HOLD, FAILSAFE_TRIM = 0, 1, 2     # sim_bridge.app.failsafe states

GCS_SYSTEM_ID = 2             # the vehicle, as on the HIL link (the plant is system 2 there)
VEHICLE_COMPONENT_ID = 1      # MAV_COMP_ID_AUTOPILOT1: the bench as one vehicle
FCS_COMPONENT_ID = 191        # MAV_COMP_ID_ONBOARD_COMPUTER: the flight computer's own HEARTBEAT, forwarded
MAV_TYPE_VEHICLE = 0          # MAV_TYPE_GENERIC (see the module docstring)


def mode_map_entry() -> dict:
    """The entry `hsv dialect install` merges into ~/.pymavlink/custom_mode_map.json."""
    return {str(MAV_TYPE_VEHICLE): {str(i): name for i, name in enumerate(MODE_NAMES)}}


class VehicleStatus:
    """The plant's state as the ground-station port needs it, refreshed by the plant each cycle.

    Units: the paper's (ft, ft/s, rad, rad/s); the port converts to SI at the edge.
    """

    __slots__ = ("t_us", "V_fps", "h_ft", "gamma_rad", "alpha_rad", "q_radps", "elevator_rad",
                 "throttle", "failsafe", "fcs_mode", "fcs_heartbeat_ns", "fcs_restarts",
                 "sensors_valid", "link_datagrams_in", "link_counts", "late_commands",
                 "missing_at_deadline", "step", "n_steps", "diverged")

    def __init__(self, n_steps: int = 0, link_counts=None) -> None:
        self.t_us = 0                 # simulated time [us]
        self.V_fps = 0.0
        self.h_ft = 0.0
        self.gamma_rad = 0.0
        self.alpha_rad = 0.0
        self.q_radps = 0.0
        self.elevator_rad = 0.0       # applied elevator [rad]
        self.throttle = 0.0           # applied throttle setting [-]
        self.failsafe = FAILSAFE_NORMAL
        self.fcs_mode = FCS_MODE_UNKNOWN
        self.fcs_heartbeat_ns = 0     # CLOCK_MONOTONIC of the flight computer's last HEARTBEAT (0: none)
        self.fcs_restarts = 0         # flight-computer address changes seen by the plant
        self.sensors_valid = 0        # HSV_SENSOR.valid of the last sample (fcs/law/records.py VALID_*)
        self.link_datagrams_in = 0    # datagrams received on the HIL link
        self.link_counts = link_counts  # the HIL receiver's per-reason counters (live array, read at 1 Hz)
        self.late_commands = 0
        self.missing_at_deadline = 0
        self.step = 0                 # steps integrated so far
        self.n_steps = n_steps
        self.diverged = ""            # why the vehicle left the envelope ("" while it has not)


def vehicle_mode(s: VehicleStatus) -> int:
    """The combined custom mode of the table above (the more severe condition wins)."""
    if s.failsafe == FAILSAFE_TRIM:
        return MODE_TRIM
    if s.failsafe == FAILSAFE_HOLD:
        return MODE_HOLD
    if s.fcs_mode == FCS_MODE_SAFE:
        return MODE_SAFE
    return MODE_NORMAL
