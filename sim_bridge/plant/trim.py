"""Trim solver and linearisation of the plant, eqs (1)-(5) at gamma = 0, q = 0.

`trim(params, V_fps, h_ft)` finds alpha, deltaE, beta with Vdot = gammadot = qdot = 0 by Newton's
method on the exact residuals (central-difference Jacobian), polished until the residuals are at
the floating-point floor (|Vdot| [ft/s^2], |gammadot| [rad/s], |qdot| [rad/s^2] < 1e-9).
`idle_deceleration_fps2` is how fast the vehicle loses speed from that trim with the throttle at its
lowest: the bound of a slow-down (drag is all that decelerates it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_bridge.plant.model import IX_BETA, IX_GAMMA, IX_Q, IX_V, N_STATE, coeffs, rhs
from sim_bridge.plant.params import PlantParams

V_TRIM_FPS = 15060.0
H_TRIM_FT = 110000.0


@dataclass(frozen=True)
class Trim:
    V_fps: float
    h_ft: float
    alpha_rad: float
    elevator_rad: float
    beta: float
    residual: tuple[float, float, float]  # Vdot, gammadot, qdot at the solution

    def state(self) -> np.ndarray:
        """Plant state at trim: V, h, gamma=0, alpha, q=0, beta, beta_dot=0."""
        return np.array([self.V_fps, self.h_ft, 0.0, self.alpha_rad, 0.0, self.beta, 0.0])

    def inputs(self) -> np.ndarray:
        """Plant inputs at trim: beta_c = beta, deltaE."""
        return np.array([self.beta, self.elevator_rad])


def _residual(z: np.ndarray, V: float, h: float, c) -> np.ndarray:
    alpha, dE, beta = z
    d = rhs(V, h, 0.0, alpha, 0.0, beta, 0.0, beta, dE, c)
    return np.array([d[IX_V], d[IX_GAMMA], d[IX_Q]])


def trim(params: PlantParams, V_fps: float = V_TRIM_FPS, h_ft: float = H_TRIM_FT,
         guess=(0.03, -0.007, 0.18), max_iter: int = 50) -> Trim:
    """Level-flight trim (gamma = 0, q = 0) of `params` at V_fps, h_ft."""
    if V_fps <= 0:
        raise ValueError(f"trim speed must be positive, got {V_fps} ft/s")
    c = coeffs(params)
    z = np.array(guess, dtype=float)
    step = np.array([1e-7, 1e-7, 1e-7])
    for _ in range(max_iter):
        r = _residual(z, V_fps, h_ft, c)
        J = np.empty((3, 3))
        for j in range(3):
            dz = np.zeros(3)
            dz[j] = step[j]
            J[:, j] = (_residual(z + dz, V_fps, h_ft, c) - _residual(z - dz, V_fps, h_ft, c)) / (2 * step[j])
        dz = np.linalg.solve(J, -r)
        z = z + dz
        if np.max(np.abs(dz)) < 1e-15:
            break
    r = _residual(z, V_fps, h_ft, c)
    if not np.all(np.abs(r) < 1e-9):
        raise RuntimeError(f"trim did not converge at V={V_fps} ft/s, h={h_ft} ft: residual {r}")
    return Trim(V_fps, h_ft, float(z[0]), float(z[1]), float(z[2]), tuple(float(v) for v in r))


def idle_deceleration_fps2(params: PlantParams, V_fps: float = V_TRIM_FPS, h_ft: float = H_TRIM_FT,
                           throttle: float = 0.0) -> float:
    """-Vdot [ft/s^2] at the level trim of `params` at (V_fps, h_ft) with the engine settled at `throttle`
    (0: no thrust, eq (14)), the trim's alpha and elevator held: (D - T cos alpha) / m, eq (1) at gamma = 0."""
    t = trim(params, V_fps, h_ft)
    x = t.state()
    x[IX_BETA] = throttle
    return -rhs(*x.tolist(), throttle, t.elevator_rad, coeffs(params))[IX_V]


def linearise(params: PlantParams, x0: np.ndarray, u0: np.ndarray, rel_step: float = 1e-6):
    """Central-difference Jacobians A = df/dx (7x7) and B = df/du (7x2) at (x0, u0)."""
    c = coeffs(params)

    def f(x, u):
        return np.array(rhs(*x, *u, c))

    A = np.empty((N_STATE, N_STATE))
    for j in range(N_STATE):
        dx = np.zeros(N_STATE)
        dx[j] = rel_step * max(1.0, abs(x0[j]))
        A[:, j] = (f(x0 + dx, u0) - f(x0 - dx, u0)) / (2 * dx[j])
    B = np.empty((N_STATE, 2))
    for j in range(2):
        du = np.zeros(2)
        du[j] = rel_step * max(1.0, abs(u0[j]))
        B[:, j] = (f(x0, u0 + du) - f(x0, u0 - du)) / (2 * du[j])
    return A, B
