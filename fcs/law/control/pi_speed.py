"""PI airspeed controller of section VII.a, with anti-windup (ERRATA E6 units).

beta_c = I + kp (V_d - V), I' = ki (V_d - V), speed error in ft/s, throttle as a fraction; the
integrator starts at trim throttle. Anti-windup by conditional integration: when the command is
clamped to [throttle_min, throttle_max] and the error would push it further out, I is held.
`frozen` (safe mode) holds I whatever the error. Time is injected (dt_s); no clock is read.
The clamp is the tighter of the PI's own range and the throttle actuator's limits the flight computer
knows (fcs.law.hardware.ActuatorKnowledge): the command never leaves what the engine accepts, and I does
not wind up against a limit it cannot see.
"""
from __future__ import annotations

import math

from fcs.law.config import PIConfig


class PISpeedController:
    def __init__(self, cfg: PIConfig, throttle_trim: float, actuator_min: float = -math.inf,
                 actuator_max: float = math.inf) -> None:
        self.cfg = cfg
        self.lo = max(cfg.throttle_min, actuator_min)
        self.hi = min(cfg.throttle_max, actuator_max)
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
        if u > self.hi:
            u, self.saturated, pushing_out = self.hi, True, e > 0
        elif u < self.lo:
            u, self.saturated, pushing_out = self.lo, True, e < 0
        else:
            self.saturated, pushing_out = False, False
        if not (pushing_out or self.frozen):
            self.integral += c.ki_per_fps_s * e * dt_s
        return u
