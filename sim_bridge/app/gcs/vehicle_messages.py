"""The messages of the ground-station port, built from a VehicleStatus (paper units in, SI out).

Streams (rates in port.py): HEARTBEAT and SYS_STATUS at 1 Hz; ATTITUDE, VFR_HUD,
LOCAL_POSITION_NED, ALTITUDE and GLOBAL_POSITION_INT at --gcs-rate-hz. The vehicle flies due
east from a fixed origin; its downrange distance is integrated from V cos(gamma) over simulated time.
Mach 15 (about 4,590 m/s) travels in float fields: VFR_HUD airspeed/groundspeed/climb, LOCAL_POSITION_NED
vy/vz, ALTITUDE. GLOBAL_POSITION_INT's velocities are int16 cm/s (at most 327.67 m/s): its east
velocity vy saturates at 32767; use the float messages. VFR_HUD.throttle is a percentage
clamped to 0..100 (the throttle setting may reach 2.0 = 200 %).

SYS_STATUS: sensors present = the sensor suite's channels (V -> DIFFERENTIAL_PRESSURE, h ->
ABSOLUTE_PRESSURE, q -> 3D_GYRO, theta -> AHRS, gamma/alpha of the paper's full-state suite ->
EXTERNAL_GROUND_TRUTH) plus the flight computer's loops (ANGULAR_RATE_CONTROL, ATTITUDE_STABILIZATION,
Z_ALTITUDE_CONTROL: healthy in mode NORMAL only) and the actuators (MOTOR_OUTPUTS: unhealthy in a plant
failsafe); GEOFENCE only in health (there is no fence, so none is breached). load: the plant
process's CPU use over the last second [0.1 %]. drop_rate_comm: datagrams
refused on the HIL link over the last second [0.01 %]; errors_comm: refused HIL datagrams in total;
errors_count1: late commands; errors_count2: intervals without their own command; errors_count3:
datagrams refused on this port; errors_count4: flight-computer restarts (all saturate at 65535).
"""
from __future__ import annotations

import math

from fcs.law.records import VALID_ALPHA, VALID_GAMMA, VALID_H, VALID_Q, VALID_THETA, VALID_V
from fcs.icd.wire_units import FT_TO_M
from sim_bridge.app.gcs.status import (MAV_TYPE_VEHICLE, MODE_ENDED, MODE_HOLD, MODE_NORMAL, MODE_SAFE,
                                           MODE_TRIM, VehicleStatus)

ORIGIN_LAT_DEG = 28.5    # an arbitrary origin over the ocean, east of Cape Canaveral
ORIGIN_LON_DEG = -80.0
EARTH_RADIUS_M = 6_371_000.0
INT16_MAX = 32767
U16_MAX = 65535
STATUSTEXT_CHUNK = 50


def _u16(v: int) -> int:
    return max(0, min(U16_MAX, int(v)))


class VehicleMessages:
    def __init__(self, dialect) -> None:
        self.d = dialect
        self.downrange_m = 0.0
        self.h0_m: float | None = None  # altitude when the port first saw the vehicle ("home")
        self._last_t_us = -1
        self._text_id = 0
        d = dialect
        self._state = {MODE_NORMAL: d.MAV_STATE_ACTIVE, MODE_SAFE: d.MAV_STATE_CRITICAL,
                       MODE_HOLD: d.MAV_STATE_CRITICAL, MODE_TRIM: d.MAV_STATE_EMERGENCY,
                       MODE_ENDED: d.MAV_STATE_POWEROFF}
        self._sensor_bits = ((VALID_V, d.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE),
                             (VALID_H, d.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
                             (VALID_Q, d.MAV_SYS_STATUS_SENSOR_3D_GYRO),
                             (VALID_THETA, d.MAV_SYS_STATUS_AHRS),
                             (VALID_GAMMA | VALID_ALPHA, d.MAV_SYS_STATUS_SENSOR_EXTERNAL_GROUND_TRUTH))
        self._control_bits = (d.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                              | d.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                              | d.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL)

    def update(self, s: VehicleStatus) -> None:
        """Integrate the downrange distance over the simulated time since the last update."""
        if self.h0_m is None:
            self.h0_m = s.h_ft * FT_TO_M
        if self._last_t_us >= 0 and s.t_us > self._last_t_us:
            self.downrange_m += s.V_fps * FT_TO_M * math.cos(s.gamma_rad) * (s.t_us - self._last_t_us) * 1e-6
        self._last_t_us = s.t_us

    # -- 1 Hz -------------------------------------------------------------------------------------
    def heartbeat(self, mode: int):
        d = self.d
        base = d.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | d.MAV_MODE_FLAG_HIL_ENABLED
        if mode != MODE_ENDED:
            base |= d.MAV_MODE_FLAG_SAFETY_ARMED
        return d.MAVLink_heartbeat_message(MAV_TYPE_VEHICLE, d.MAV_AUTOPILOT_GENERIC, base, mode,
                                           self._state[mode], 3)

    def fcs_heartbeat(self, fcs_mode: int):
        """The flight computer's HEARTBEAT as the plant last received it (custom_mode 0 normal, 1 safe)."""
        d = self.d
        return d.MAVLink_heartbeat_message(d.MAV_TYPE_ONBOARD_CONTROLLER, d.MAV_AUTOPILOT_GENERIC,
                                           d.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | d.MAV_MODE_FLAG_HIL_ENABLED,
                                           max(0, fcs_mode),
                                           d.MAV_STATE_CRITICAL if fcs_mode == 1 else d.MAV_STATE_ACTIVE, 3)

    def sys_status(self, s: VehicleStatus, mode: int, load_permille: int, drop_rate_cpct: int,
                   link_rejected: int, port_rejected: int):
        d = self.d
        present = self._control_bits | d.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        for valid_bits, bit in self._sensor_bits:
            if s.sensors_valid & valid_bits:
                present |= bit
        health = present | d.MAV_SYS_STATUS_GEOFENCE  # no fence, none breached (MAVProxy reads this bit)
        if mode != MODE_NORMAL:
            health &= ~self._control_bits
        if mode in (MODE_HOLD, MODE_TRIM):
            health &= ~d.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        return d.MAVLink_sys_status_message(present, present, health, _u16(load_permille), U16_MAX, -1, -1,
                                            _u16(drop_rate_cpct), _u16(link_rejected), _u16(s.late_commands),
                                            _u16(s.missing_at_deadline), _u16(port_rejected),
                                            _u16(s.fcs_restarts), 0, 0, 0)

    # -- streams ----------------------------------------------------------------------------------
    def attitude(self, s: VehicleStatus):
        return self.d.MAVLink_attitude_message((s.t_us // 1000) & 0xFFFFFFFF, 0.0, s.alpha_rad + s.gamma_rad,
                                               math.pi / 2, 0.0, s.q_radps, 0.0)

    def vfr_hud(self, s: VehicleStatus):
        V = s.V_fps * FT_TO_M
        return self.d.MAVLink_vfr_hud_message(V, V * math.cos(s.gamma_rad), 90,
                                              max(0, min(100, int(round(s.throttle * 100)))),
                                              s.h_ft * FT_TO_M, V * math.sin(s.gamma_rad))

    def local_position_ned(self, s: VehicleStatus):
        V = s.V_fps * FT_TO_M
        return self.d.MAVLink_local_position_ned_message((s.t_us // 1000) & 0xFFFFFFFF, 0.0, self.downrange_m,
                                                         -s.h_ft * FT_TO_M, 0.0, V * math.cos(s.gamma_rad),
                                                         -V * math.sin(s.gamma_rad))

    def altitude(self, s: VehicleStatus):
        h = s.h_ft * FT_TO_M
        rel = h - (self.h0_m if self.h0_m is not None else h)
        return self.d.MAVLink_altitude_message(s.t_us, h, h, rel, rel, h, h)

    def global_position_int(self, s: VehicleStatus):
        V = s.V_fps * FT_TO_M
        h_mm = int(s.h_ft * FT_TO_M * 1000)
        lon = ORIGIN_LON_DEG + math.degrees(self.downrange_m / (EARTH_RADIUS_M * math.cos(math.radians(ORIGIN_LAT_DEG))))
        lon = (lon + 180.0) % 360.0 - 180.0
        vy = min(INT16_MAX, int(V * math.cos(s.gamma_rad) * 100))  # saturates at Mach 15
        vz = max(-INT16_MAX, min(INT16_MAX, int(-V * math.sin(s.gamma_rad) * 100)))
        rel_mm = h_mm - int((self.h0_m or 0.0) * 1000)
        return self.d.MAVLink_global_position_int_message((s.t_us // 1000) & 0xFFFFFFFF, int(ORIGIN_LAT_DEG * 1e7),
                                                          int(lon * 1e7), h_mm, rel_mm, 0, vy, vz, 9000)

    # -- answers and events -----------------------------------------------------------------------
    def statustext(self, severity: int, text: str) -> list:
        """STATUSTEXT of `text` (ASCII), in 50-character chunks sharing one id when longer."""
        raw = text.encode("ascii", "replace")
        if len(raw) <= STATUSTEXT_CHUNK:
            return [self.d.MAVLink_statustext_message(severity, raw, 0, 0)]
        self._text_id = self._text_id % 65535 + 1
        chunks = [raw[i:i + STATUSTEXT_CHUNK] for i in range(0, len(raw), STATUSTEXT_CHUNK)]
        return [self.d.MAVLink_statustext_message(severity, c, self._text_id, i) for i, c in enumerate(chunks)]

    def param_value(self, name: bytes, value: float, count: int, index: int):
        return self.d.MAVLink_param_value_message(name, value, self.d.MAV_PARAM_TYPE_REAL32, count, index)

    def param_error(self, sysid: int, compid: int, name: bytes, index: int, error: int):
        return self.d.MAVLink_param_error_message(sysid, compid, name, index, error)

    def command_ack(self, command: int, result: int, sysid: int, compid: int):
        return self.d.MAVLink_command_ack_message(command, result, 0, 0, sysid, compid)

    def mission_count(self, sysid: int, compid: int, mission_type: int):
        return self.d.MAVLink_mission_count_message(sysid, compid, 0, mission_type)

    def autopilot_version(self):
        d = self.d
        caps = d.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | d.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | \
            d.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        return d.MAVLink_autopilot_version_message(caps, 0x00010000, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0,
                                                   [0] * 18)

    def ftp_reply(self, request_payload: bytes, sysid: int, compid: int, ack: bool, error: int):
        """FILE_TRANSFER_PROTOCOL ACK/NAK of a request (this vehicle has no files)."""
        p = bytearray(251)
        seq = (request_payload[0] | (request_payload[1] << 8)) + 1
        p[0], p[1] = seq & 0xFF, (seq >> 8) & 0xFF
        p[2] = request_payload[2]                 # session
        p[3] = 128 if ack else 129                # opcode: ACK / NAK
        p[4] = 0 if ack else 1                    # size
        p[5] = request_payload[3]                 # req_opcode
        if not ack:
            p[12] = error
        return self.d.MAVLink_file_transfer_protocol_message(0, sysid, compid, list(p))

    def timesync_reply(self, ts1: int, now_ns: int):
        return self.d.MAVLink_timesync_message(now_ns, ts1)
