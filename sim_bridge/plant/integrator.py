"""Fixed-step classical RK4 for the plant, with the input held constant over the step (ZOH).

The state lives in a preallocated list of 7 floats that every step overwrites in place; the four
stage derivatives are plain float tuples from `model.rhs`, so a step creates no numpy arrays.
With an elevator servo (sim_bridge.plant.actuators) its two states (deflection dE [rad], rate dE_dot [rad/s])
are integrated in the same RK4 step as the airframe: every stage's aerodynamics use that stage's
servo deflection, so the lag and the rate limit act inside the step. Throttle limits and a position
limit without a servo clamp the held commands (exact under zero-order hold).
"""
from __future__ import annotations

import numpy as np

from sim_bridge.plant import actuators as act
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


def rk4_step_servo(x: list, sv: list, beta_c: float, dE_c: float, dt_s: float, c: Coeffs, s: act.Coeffs) -> None:
    """Advance airframe x (7 floats) and servo sv = [dE, dE_dot] by dt_s in place, command dE_c held."""
    V, h, g, a, q, b, bd = x
    e, ed = sv
    hs = 0.5 * dt_s
    k1 = rhs(V, h, g, a, q, b, bd, beta_c, e, c)
    s1 = act.servo_rhs(e, ed, dE_c, s)
    e2 = e + hs * s1[0]
    k2 = rhs(V + hs * k1[0], h + hs * k1[1], g + hs * k1[2], a + hs * k1[3], q + hs * k1[4],
             b + hs * k1[5], bd + hs * k1[6], beta_c, e2, c)
    s2 = act.servo_rhs(e2, ed + hs * s1[1], dE_c, s)
    e3 = e + hs * s2[0]
    k3 = rhs(V + hs * k2[0], h + hs * k2[1], g + hs * k2[2], a + hs * k2[3], q + hs * k2[4],
             b + hs * k2[5], bd + hs * k2[6], beta_c, e3, c)
    s3 = act.servo_rhs(e3, ed + hs * s2[1], dE_c, s)
    e4 = e + dt_s * s3[0]
    k4 = rhs(V + dt_s * k3[0], h + dt_s * k3[1], g + dt_s * k3[2], a + dt_s * k3[3], q + dt_s * k3[4],
             b + dt_s * k3[5], bd + dt_s * k3[6], beta_c, e4, c)
    s4 = act.servo_rhs(e4, ed + dt_s * s3[1], dE_c, s)
    w = dt_s / 6.0
    for i in range(N_STATE):
        x[i] += w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    sv[0] = e + w * (s1[0] + 2.0 * s2[0] + 2.0 * s3[0] + s4[0])
    sv[1] = ed + w * (s1[1] + 2.0 * s2[1] + 2.0 * s3[1] + s4[1])


class PlantIntegrator:
    """The plant's truth state and its RK4 stepping; `substeps` RK4 steps per call of `step`.

    `actuators` (sim_bridge.plant.actuators.ActuatorSpec, default ideal) adds the elevator servo states
    (`servo` = [dE, dE_dot], starting at rest at `elevator0_rad`) and the command limits.
    """

    def __init__(self, params: PlantParams, x0, substeps: int = 1,
                 actuators: act.ActuatorSpec | None = None, elevator0_rad: float = 0.0) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (N_STATE,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial state must be {N_STATE} finite numbers, got {x0}")
        self.params = params
        self.c = coeffs(params)
        self.substeps = substeps
        self.x = [float(v) for v in x0]
        a = actuators or act.ActuatorSpec()
        self.actuators = a
        self.ideal = a.is_ideal
        self.sc = act.Coeffs(a)
        self.servo = [float(elevator0_rad), 0.0] if a.has_servo else None
        self.thr_lo = a.throttle_min if a.throttle_min is not None else -np.inf
        self.thr_hi = a.throttle_max if a.throttle_max is not None else np.inf

    def limited_throttle(self, beta_c: float) -> float:
        """beta_c within the throttle limits (what the engine gets)."""
        return min(max(beta_c, self.thr_lo), self.thr_hi)

    def applied_elevator_rad(self, dE_c: float) -> float:
        """The deflection the airframe sees now: the servo's, else the command within the limit."""
        if self.servo is not None:
            return self.servo[0]
        L = self.sc.L
        return min(max(dE_c, -L), L)

    def step(self, beta_c: float, dE: float, dt_s: float) -> None:
        """Integrate over dt_s with (beta_c, dE) held (zero-order hold)."""
        if not self.ideal:
            self._step_actuated(self.limited_throttle(beta_c), dE, dt_s)
            return
        if self.substeps == 1:
            rk4_step(self.x, beta_c, dE, dt_s, self.c)
            return
        h = dt_s / self.substeps
        for _ in range(self.substeps):
            rk4_step(self.x, beta_c, dE, h, self.c)

    def _step_actuated(self, beta_c: float, dE: float, dt_s: float) -> None:
        h = dt_s / self.substeps
        if self.servo is None:
            dE = self.applied_elevator_rad(dE)
            for _ in range(self.substeps):
                rk4_step(self.x, beta_c, dE, h, self.c)
            return
        for _ in range(self.substeps):
            rk4_step_servo(self.x, self.servo, beta_c, dE, h, self.c, self.sc)

    def derivative(self, beta_c: float, dE: float) -> tuple:
        return rhs(*self.x, beta_c, dE, self.c)

    def state(self) -> np.ndarray:
        return np.array(self.x)
