"""Third-order linear command filter k/(s+a)^3 of section VII.a, discretised exactly (ZOH).

Altitude: 0.125/(s+0.5)^3, speed: 1/(s+1)^3 (unit DC gain). The state is (y, y', y'') in the
companion form y''' = -3a y'' - 3a^2 y' - a^3 y + k u; the transition matrix and input vector are
exp(A dt) and int_0^dt exp(A s) ds B, computed once at construction (never on the hot path) from the
exponential of the augmented 4x4 matrix (`expm_small`: scaling and squaring of a Taylor series, within a
few ulp of scipy.linalg.expm for these matrices and without importing scipy, which costs 0.2-0.6 s of a
warm restart); each step is then nine multiply-adds on floats. y' and y'' are the exact derivatives of the
filtered demand that the guidance law needs (Assumption 3).
"""
from __future__ import annotations

import numpy as np


def expm_small(M: np.ndarray) -> np.ndarray:
    """exp(M) of a small square matrix: scaled to an infinity norm <= 1/4, Taylor series to machine
    precision (at most 30 terms; 1/4**19/19! < 1e-29), then squared back (construction only)."""
    n = len(M)
    norm = float(np.max(np.sum(np.abs(M), axis=1)))
    s = int(np.ceil(np.log2(norm / 0.25))) if norm > 0.25 else 0
    X = M / 2.0 ** s
    E = np.eye(n)
    term = np.eye(n)
    for k in range(1, 30):
        term = term @ X / k
        E = E + term
        if not np.any(np.abs(term) > 1e-17 * np.abs(E)):
            break
    for _ in range(s):
        E = E @ E
    return E


class ThirdOrderFilter:
    """y(s)/u(s) = gain / (s + pole)^3; outputs y, y_dot, y_ddot at the current sample."""

    def __init__(self, gain: float, pole_radps: float, dt_s: float) -> None:
        if gain <= 0 or pole_radps <= 0 or dt_s <= 0:
            raise ValueError("command filter gain, pole and dt must be positive")
        a = pole_radps
        A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-a ** 3, -3 * a ** 2, -3 * a]])
        B = np.array([0.0, 0.0, gain])
        M = np.zeros((4, 4))
        M[:3, :3] = A
        M[:3, 3] = B
        E = expm_small(M * dt_s)  # [[Phi, Gamma], [0, 1]]: exact zero-order-hold discretisation
        self._phi = tuple(tuple(float(v) for v in row) for row in E[:3, :3])
        self._gam = tuple(float(v) for v in E[:3, 3])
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

    def advance(self, u: float) -> None:
        """Advance one step with the input u held over the step."""
        p, g = self._phi, self._gam
        y, yd, ydd = self.y, self.y_dot, self.y_ddot
        self.y = p[0][0] * y + p[0][1] * yd + p[0][2] * ydd + g[0] * u
        self.y_dot = p[1][0] * y + p[1][1] * yd + p[1][2] * ydd + g[1] * u
        self.y_ddot = p[2][0] * y + p[2][1] * yd + p[2][2] * ydd + g[2] * u
