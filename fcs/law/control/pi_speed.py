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
        self._e, self._pushing_out = 0.0, False   # the last output's error [ft/s] and clamp (for advance)

    def reset(self, throttle: float | None = None) -> None:
        self.integral = self.throttle_trim if throttle is None else throttle
        self.saturated = False

    def state(self) -> dict:
        return {"integral": self.integral}

    def set_state(self, d: dict) -> None:
        self.integral = float(d["integral"])

    def output(self, V_d_fps: float, V_fps: float) -> float:
        """Throttle command beta_c for this sample (the integrator is not advanced: `advance`)."""
        c = self.cfg
        e = self._e = V_d_fps - V_fps
        u = self.integral + c.kp_per_fps * e
        if u > self.hi:
            u, self.saturated, self._pushing_out = self.hi, True, e > 0
        elif u < self.lo:
            u, self.saturated, self._pushing_out = self.lo, True, e < 0
        else:
            self.saturated, self._pushing_out = False, False
        return u

    def advance(self, dt_s: float) -> None:
        """The integrator over dt_s [s] since the last cycle (n cycles: n dt in one step), with this
        cycle's error, held while the command is clamped and the error pushes it out or while frozen."""
        if not (self._pushing_out or self.frozen):
            self.integral += self.cfg.ki_per_fps_s * self._e * dt_s
