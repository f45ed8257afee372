"""Third-order linear command filter k/(s+a)^3 of section VII.a, discretised exactly (ZOH).

Altitude: 0.125/(s+0.5)^3, speed: 1/(s+1)^3 (unit DC gain). The state is (y, y', y'') in the
companion form y''' = -3a y'' - 3a^2 y' - a^3 y + k u; the transition matrix and input vector are
exp(A dt) and int_0^dt exp(A s) ds B, computed once (scipy's expm at construction, never on the hot
path; the paper's two filters at 1 kHz are tabulated to the bit in zoh_table.py); each step is then nine multiply-adds on floats. y' and y'' are the exact derivatives of the
filtered demand that the guidance law needs (Assumption 3).
"""
from __future__ import annotations

import numpy as np

from fcs.law.control.zoh_table import ZOH


class ThirdOrderFilter:
    """y(s)/u(s) = gain / (s + pole)^3; outputs y, y_dot, y_ddot at the current sample (strictly proper:
    the output is the state), `advance(u)` to the next one, `sync(n, u)` over missed cycles."""

    def __init__(self, gain: float, pole_radps: float, dt_s: float) -> None:
        if gain <= 0 or pole_radps <= 0 or dt_s <= 0:
            raise ValueError("command filter gain, pole and dt must be positive")
        a = pole_radps
        self._phi, self._gam = ZOH.get((gain, pole_radps, dt_s)) or zoh_discretise(gain, pole_radps, dt_s)
        self.dc_gain = gain / a ** 3
        self.y = 0.0
        self.y_dot = 0.0
        self.y_ddot = 0.0

    def reset(self, u0: float) -> None:
        """Steady state for a constant input u0: y = dc_gain * u0, derivatives zero."""
        self.y = self.dc_gain * u0
        self.y_dot = 0.0
        self.y_ddot = 0.0

    def state(self) -> dict:
        return {"y": self.y, "y_dot": self.y_dot, "y_ddot": self.y_ddot}

    def set_state(self, d: dict) -> None:
        self.y, self.y_dot, self.y_ddot = float(d["y"]), float(d["y_dot"]), float(d["y_ddot"])

    def sync(self, n_missed: int, u_held: float) -> None:
        """The n_missed cycles since the last one, with the input u_held held over them."""
        for _ in range(n_missed):
            self.advance(u_held)

    def advance(self, u: float) -> None:
        """Advance one step with the input u held over the step."""
        p, g = self._phi, self._gam
        y, yd, ydd = self.y, self.y_dot, self.y_ddot
        self.y = p[0][0] * y + p[0][1] * yd + p[0][2] * ydd + g[0] * u
        self.y_dot = p[1][0] * y + p[1][1] * yd + p[1][2] * ydd + g[1] * u
        self.y_ddot = p[2][0] * y + p[2][1] * yd + p[2][2] * ydd + g[2] * u


def zoh_discretise(gain: float, pole_radps: float, dt_s: float) -> tuple[tuple, tuple]:
    """(Phi, Gamma) of gain/(s + pole)^3 in companion form, held input over dt_s: the exponential of
    the augmented matrix [[A, B], [0, 0]] dt is [[Phi, Gamma], [0, 1]] (scipy.linalg.expm)."""
    from scipy.linalg import expm  # heavy (about 0.1-0.3 s): only for filters not in zoh_table
    a = pole_radps
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-a ** 3, -3 * a ** 2, -3 * a]])
    B = np.array([0.0, 0.0, gain])
    M = np.zeros((4, 4))
    M[:3, :3] = A
    M[:3, 3] = B
    E = expm(M * dt_s)
    return tuple(tuple(float(v) for v in row) for row in E[:3, :3]), tuple(float(v) for v in E[:3, 3])
