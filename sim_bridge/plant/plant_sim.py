"""The simulated vehicle as its flight computer sees it: truth state, sensors, actuators.

`PlantSim` is shared by the in-process runner and the `sim-bridge` process, so both produce the
same numbers: `sample(out)` fills a SensorSample from the truth state through the sensor model,
`apply(cmd)` latches an actuator command (zero-order hold), `advance()` integrates one step (with
the actuator model of sim_bridge.plant.actuators: servo states inside the RK4 step, limits on the commands).
The sample carries the actuator positions back (`elevator_applied_rad`: the servo's deflection, or the
command within its limit; `throttle_applied`: beta_c within the throttle limits); with ideal actuators
these are the latched commands.
"""
from __future__ import annotations

import math

import numpy as np

from fcs.law.records import (VALID_ALPHA, VALID_GAMMA, VALID_H, VALID_Q, VALID_THETA, VALID_V,
                          ActuatorCommand, SensorSample)
from sim_bridge.plant.actuators import ActuatorSpec
from sim_bridge.plant.integrator import PlantIntegrator
from sim_bridge.plant.model import IX_ALPHA, IX_GAMMA, IX_H, IX_Q, IX_V
from sim_bridge.plant.params import PlantParams
from sim_bridge.plant.sensors import make_sensor_model, sensor_spec

SUITES = {
    "full": VALID_V | VALID_H | VALID_GAMMA | VALID_ALPHA | VALID_Q | VALID_THETA,  # section IV
    "air-data": VALID_V | VALID_H | VALID_Q,                                         # section VI
    "air-data+ins": VALID_V | VALID_H | VALID_Q | VALID_THETA,
}

# Divergence envelope: outside it the run is declared diverged (and stopped).
DIVERGENCE_LIMITS = {"alpha_rad": math.radians(30.0), "gamma_rad": math.radians(30.0),
                     "dh_ft": 20000.0, "dV_fps": 3000.0, "q_radps": 2.0}
_ALPHA_LIM, _GAMMA_LIM, _DH_LIM, _DV_LIM, _Q_LIM = DIVERGENCE_LIMITS.values()


class PlantSim:
    def __init__(self, params: PlantParams, x0, dt_s: float, suite: str = "full",
                 substeps: int = 1, sensor_model=None, u0=None, actuators: ActuatorSpec | None = None) -> None:
        if suite not in SUITES:
            raise ValueError(f"unknown sensor suite {suite!r}; known: {', '.join(SUITES)}")
        self.integ = PlantIntegrator(params, x0, substeps, actuators, 0.0 if u0 is None else float(u0[1]))
        self.dt_s = dt_s
        self.valid_mask = SUITES[suite]
        self.sensor_model = sensor_model
        self.step_index = 0
        self.h0_ft = float(x0[IX_H])
        self.V0_fps = float(x0[IX_V])
        self.beta_c = float(x0[5]) if u0 is None else float(u0[0])       # actuators at start [-], [rad]
        self.elevator_rad = 0.0 if u0 is None else float(u0[1])
        self.flags = 0

    @property
    def t_us(self) -> int:
        return self.step_index * int(round(self.dt_s * 1e6))

    def sample(self, out: SensorSample) -> None:
        """The sensor sample of the present state (step, time, measured channels, valid bits)."""
        x = self.integ.x
        out.step = self.step_index
        out.t_us = self.t_us
        out.valid = self.valid_mask
        out.plant_flags = self.flags
        if self.integ.ideal:
            out.elevator_applied_rad = self.elevator_rad  # actuator position feedback
            out.throttle_applied = self.beta_c
        else:
            out.elevator_applied_rad = self.integ.applied_elevator_rad(self.elevator_rad)
            out.throttle_applied = self.integ.limited_throttle(self.beta_c)
        if self.sensor_model is None:
            out.V_fps = x[IX_V]
            out.h_ft = x[IX_H]
            out.gamma_rad = x[IX_GAMMA]
            out.alpha_rad = x[IX_ALPHA]
            out.q_radps = x[IX_Q]
            out.theta_rad = x[IX_ALPHA] + x[IX_GAMMA]
        else:
            self.sensor_model.measure(x, self.step_index, out)
        if not self.valid_mask & VALID_GAMMA:
            out.gamma_rad = 0.0
        if not self.valid_mask & VALID_ALPHA:
            out.alpha_rad = 0.0
        if not self.valid_mask & VALID_THETA:
            out.theta_rad = 0.0

    def apply(self, cmd: ActuatorCommand) -> None:
        """Latch the actuator command (held until the next one)."""
        self.elevator_rad = cmd.elevator_rad
        self.beta_c = cmd.throttle

    def advance(self) -> None:
        self.integ.step(self.beta_c, self.elevator_rad, self.dt_s)
        self.step_index += 1

    def diverged(self) -> str:
        """'' while inside the envelope, else the name of the violated limit (one expression per step;
        the sum of the state is finite only if every element is)."""
        x = self.integ.x
        if (math.isfinite(sum(x)) and abs(x[IX_ALPHA]) <= _ALPHA_LIM and abs(x[IX_GAMMA]) <= _GAMMA_LIM
                and abs(x[IX_H] - self.h0_ft) <= _DH_LIM and abs(x[IX_V] - self.V0_fps) <= _DV_LIM
                and abs(x[IX_Q]) <= _Q_LIM):
            return ""
        return self._violated_limit()

    def _violated_limit(self) -> str:
        x = self.integ.x
        for v in x:
            if not math.isfinite(v):
                return "non-finite state"
        if abs(x[IX_ALPHA]) > _ALPHA_LIM:
            return "|alpha| > 30 deg"
        if abs(x[IX_GAMMA]) > _GAMMA_LIM:
            return "|gamma| > 30 deg"
        if abs(x[IX_H] - self.h0_ft) > _DH_LIM:
            return "|h - h0| > 20000 ft"
        if abs(x[IX_V] - self.V0_fps) > _DV_LIM:
            return "|V - V0| > 3000 ft/s"
        if abs(x[IX_Q]) > _Q_LIM:
            return "|q| > 2 rad/s"
        return "non-finite state"  # the sum overflowed: a huge but finite state

    def state(self) -> np.ndarray:
        return self.integ.state()


def make_plant(sc) -> PlantSim:
    """The plant of a scenario (sim_bridge.plant.scenario.PlantScenario, or anything with its fields): with
    `plant_kernels` "compiled" (the default) sim_bridge.plant.kernels.plant_sim.CompiledPlantSim, else this
    reference."""
    if getattr(sc, "plant_kernels", "compiled") == "compiled":
        from sim_bridge.plant.kernels.plant_sim import CompiledPlantSim   # numba: only the compiled plant
        spec = None if sc.sensor_preset == "ideal" else sensor_spec(sc.sensor_preset)
        return CompiledPlantSim(sc.plant, sc.initial_state(), sc.dt_s, sc.sensor_suite, sc.plant_substeps, spec,
                                sc.sensor_seed, sc.initial_inputs(), sc.actuators)
    sensor_model = make_sensor_model(sc.sensor_preset, sc.dt_s, sc.sensor_seed)
    return PlantSim(sc.plant, sc.initial_state(), sc.dt_s, sc.sensor_suite, sc.plant_substeps,
                    sensor_model, sc.initial_inputs(), sc.actuators)
