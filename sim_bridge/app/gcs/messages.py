"""ATTITUDE, VFR_HUD and GLOBAL_POSITION_INT of the simulated vehicle, for ground stations.

Sent by the plant at a decimated rate (10 Hz by default) so a stock ground station or MAVProxy
shows a live vehicle. The vehicle flies due east from a fixed origin; its downrange distance is
integrated from V cos(gamma). GLOBAL_POSITION_INT carries velocities as int16 cm/s (at most
327.67 m/s): at Mach 15 (4590 m/s) the east velocity vy saturates at 32767 and the field says so, which is why the
HIL link itself uses the project's float messages (fcs/icd/dialect/hsv.xml).
"""
from __future__ import annotations

import math

from fcs.icd.wire_units import FT_TO_M

ORIGIN_LAT_DEG = 28.5    # an arbitrary origin over the ocean, east of Cape Canaveral
ORIGIN_LON_DEG = -80.0
EARTH_RADIUS_M = 6_371_000.0
INT16_MAX = 32767


class GcsMessages:
    def __init__(self, dialect) -> None:
        self.d = dialect
        self.downrange_m = 0.0

    def integrate(self, V_fps: float, gamma_rad: float, dt_s: float) -> None:
        self.downrange_m += V_fps * FT_TO_M * math.cos(gamma_rad) * dt_s

    def messages(self, t_us: int, x: list, throttle: float) -> list:
        """The three messages for plant state x (V, h, gamma, alpha, q, beta, beta_dot)."""
        d = self.d
        V, h, g, a, q = x[0], x[1], x[2], x[3], x[4]
        t_ms = (t_us // 1000) & 0xFFFFFFFF
        V_mps = V * FT_TO_M
        h_m = h * FT_TO_M
        climb_mps = V_mps * math.sin(g)
        lon = ORIGIN_LON_DEG + math.degrees(self.downrange_m / (EARTH_RADIUS_M * math.cos(math.radians(ORIGIN_LAT_DEG))))
        lon = (lon + 180.0) % 360.0 - 180.0
        vy_east_cms = min(INT16_MAX, int(V_mps * math.cos(g) * 100))  # saturates at Mach 15
        vz_cms = max(-INT16_MAX, min(INT16_MAX, int(-climb_mps * 100)))
        return [
            d.MAVLink_attitude_message(t_ms, 0.0, a + g, math.pi / 2, 0.0, q, 0.0),
            d.MAVLink_vfr_hud_message(V_mps, V_mps * math.cos(g), 90, max(0, min(100, int(throttle * 100))),
                                      h_m, climb_mps),
            d.MAVLink_global_position_int_message(t_ms, int(ORIGIN_LAT_DEG * 1e7), int(lon * 1e7),
                                                  int(h_m * 1000), int(h_m * 1000), 0, vy_east_cms, vz_cms, 9000),
        ]
