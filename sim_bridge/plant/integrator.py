"""Fixed-step classical RK4 for the plant, with the input held constant over the step (ZOH).

The state lives in a preallocated list of 7 floats that every step overwrites in place; the four
stage derivatives are plain float tuples from `model.rhs`, so a step creates no numpy arrays.
"""
from __future__ import annotations

import numpy as np

from sim_bridge.plant.model import N_STATE, Coeffs, coeffs, rhs
from sim_bridge.plant.params import PlantParams


def rk4_step(x: list, beta_c: float, dE: float, dt_s: float, c: Coeffs) -> None:
    """Advance x (list of 7 floats) by dt_s in place, inputs held constant."""
    V, h, g, a, q, b, bd = x
    hs = 0.5 * dt_s
    k1 = rhs(V, h, g, a, q, b, bd, beta_c, dE, c)
    k2 = rhs(V + hs * k1[0], h + hs * k1[1], g + hs * k1[2], a + hs * k1[3], q + hs * k1[4],
             b + hs * k1[5], bd + hs * k1[6], beta_c, dE, c)
    k3 = rhs(V + hs * k2[0], h + hs * k2[1], g + hs * k2[2], a + hs * k2[3], q + hs * k2[4],
             b + hs * k2[5], bd + hs * k2[6], beta_c, dE, c)
    k4 = rhs(V + dt_s * k3[0], h + dt_s * k3[1], g + dt_s * k3[2], a + dt_s * k3[3], q + dt_s * k3[4],
             b + dt_s * k3[5], bd + dt_s * k3[6], beta_c, dE, c)
    w = dt_s / 6.0
    for i in range(N_STATE):
        x[i] += w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


class PlantIntegrator:
    """The plant's truth state and its RK4 stepping; `substeps` RK4 steps per call of `step`."""

    def __init__(self, params: PlantParams, x0, substeps: int = 1) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (N_STATE,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial state must be {N_STATE} finite numbers, got {x0}")
        self.params = params
        self.c = coeffs(params)
        self.substeps = substeps
        self.x = [float(v) for v in x0]

    def step(self, beta_c: float, dE: float, dt_s: float) -> None:
        """Integrate over dt_s with (beta_c, dE) held (zero-order hold)."""
        if self.substeps == 1:
            rk4_step(self.x, beta_c, dE, dt_s, self.c)
            return
        h = dt_s / self.substeps
        for _ in range(self.substeps):
            rk4_step(self.x, beta_c, dE, h, self.c)

    def derivative(self, beta_c: float, dE: float) -> tuple:
        return rhs(*self.x, beta_c, dE, self.c)

    def state(self) -> np.ndarray:
        return np.array(self.x)
