"""The mission's raw commands: altitude and airspeed steps at given times (section VII).

h_cmd(t) = h0 + sum of altitude steps with t >= t_i; the same for V_cmd. These raw steps go into the
third-order command filters. Times are the flight computer's mission time [s] (tick * dt).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CommandSchedule:
    h0_ft: float = 110000.0
    V0_fps: float = 15060.0
    altitude_steps: tuple[tuple[float, float], ...] = ()  # (t_s, delta_h_ft)
    speed_steps: tuple[tuple[float, float], ...] = ()     # (t_s, delta_V_fps)

    def h_cmd_ft(self, t_s: float) -> float:
        h = self.h0_ft
        for t_i, dh in self.altitude_steps:
            if t_s >= t_i:
                h += dh
        return h

    def V_cmd_fps(self, t_s: float) -> float:
        V = self.V0_fps
        for t_i, dV in self.speed_steps:
            if t_s >= t_i:
                V += dV
        return V

    def final_h_cmd_ft(self) -> float:
        return self.h0_ft + sum(dh for _, dh in self.altitude_steps)

    def final_V_cmd_fps(self) -> float:
        return self.V0_fps + sum(dV for _, dV in self.speed_steps)
