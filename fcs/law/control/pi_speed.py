"""PI airspeed controller of section VII.a, with anti-windup (ERRATA E6 units).

beta_c = I + kp (V_d - V), I' = ki (V_d - V), speed error in ft/s, throttle as a fraction; the
integrator starts at trim throttle. Anti-windup by conditional integration: when the command is
clamped to [throttle_min, throttle_max] and the error would push it further out, I is held.
`frozen` (safe mode) holds I whatever the error. Time is injected (dt_s); no clock is read.
"""
from __future__ import annotations

from fcs.law.config import PIConfig


class PISpeedController:
    def __init__(self, cfg: PIConfig, throttle_trim: float) -> None:
        self.cfg = cfg
        self.throttle_trim = throttle_trim
        self.integral = throttle_trim
        self.saturated = False
        self.frozen = False

    def reset(self, throttle: float | None = None) -> None:
        self.integral = self.throttle_trim if throttle is None else throttle
        self.saturated = False

    def state(self) -> dict:
        return {"integral": self.integral}

    def set_state(self, d: dict) -> None:
        self.integral = float(d["integral"])

    def step(self, V_d_fps: float, V_fps: float, dt_s: float) -> float:
        """Throttle command beta_c for this sample; advances the integrator by dt_s."""
        c = self.cfg
        e = V_d_fps - V_fps
        u = self.integral + c.kp_per_fps * e
        if u > c.throttle_max:
            u, self.saturated, pushing_out = c.throttle_max, True, e > 0
        elif u < c.throttle_min:
            u, self.saturated, pushing_out = c.throttle_min, True, e < 0
        else:
            self.saturated, pushing_out = False, False
        if not (pushing_out or self.frozen):
            self.integral += c.ki_per_fps_s * e * dt_s
        return u
