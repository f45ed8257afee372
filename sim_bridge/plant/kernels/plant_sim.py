"""The compiled plant: PlantSim with its integrator's step and its sensor model's sample as kernels.

`CompiledPlantSim` is sim_bridge.plant.plant_sim.PlantSim (the same sample(), apply(), state(), the
same attributes) with
  - `integ` a CompiledIntegrator: PlantIntegrator whose state x and servo states live in a float64
    buffer (x, servo: memoryviews of it, read and written like the reference's lists) and whose
    `step` is one call of sim_bridge.plant.kernels.rk4.step, which also tests the envelope;
  - `sensor_model` a CompiledSensorModel: SensorModel whose per-sample rings, noise and quantisation
    are sim_bridge.plant.kernels.sensor.measure; the noise blocks are drawn by the reference's code
    (the same numpy Generator, the same blocks), so both paths use the same random stream.
Both agree with the reference to the bit (the same operations in the same order; tests say so).
"""
from __future__ import annotations

import numpy as np

from sim_bridge.plant.integrator import PlantIntegrator
from sim_bridge.plant.kernels.kset import warm_up
from sim_bridge.plant.params import MU_FT3_S2, R_EARTH_FT
from sim_bridge.plant.plant_sim import DIVERGENCE_LIMITS, PlantSim
from sim_bridge.plant.sensors import N_CHANNELS, SensorModel


class CompiledIntegrator(PlantIntegrator):
    """PlantIntegrator on a buffer (sim_bridge.plant.kernels.rk4), one kernel call per step."""

    def __init__(self, params, x0, substeps: int = 1, actuators=None, elevator0_rad: float = 0.0,
                 h0_ft: float = 0.0, V0_fps: float = 0.0) -> None:
        super().__init__(params, x0, substeps, actuators, elevator0_rad)
        warm_up()
        from sim_bridge.plant.kernels import rk4
        self._k = rk4
        b = self.buffer = np.zeros(rk4.N_BUFFER)
        b[rk4.B_COEFFS:rk4.B_COEFFS + rk4.N_COEFFS] = [float(v) for v in self.c]
        b[rk4.B_MU], b[rk4.B_RE] = MU_FT3_S2, R_EARTH_FT
        b[rk4.B_SERVO:rk4.B_SERVO + 4] = self.sc.L, self.sc.R, self.sc.k_pos, self.sc.k_rate
        b[rk4.B_IDEAL], b[rk4.B_HAS_SERVO], b[rk4.B_SUBSTEPS] = self.ideal, self.servo is not None, substeps
        b[rk4.B_THR_LO], b[rk4.B_THR_HI] = self.thr_lo, self.thr_hi
        b[rk4.B_H0], b[rk4.B_V0] = h0_ft, V0_fps
        b[rk4.B_LIMITS:rk4.B_LIMITS + 5] = list(DIVERGENCE_LIMITS.values())
        b[rk4.B_X:rk4.B_X + 7] = self.x
        self.x = memoryview(b[rk4.B_X:rk4.B_X + 7])
        if self.servo is not None:
            b[rk4.B_SV:rk4.B_SV + 2] = self.servo
            self.servo = memoryview(b[rk4.B_SV:rk4.B_SV + 2])
        self.outside = 0        # 1 after a step that left the envelope (PlantSim.diverged's test)

    def step(self, beta_c: float, dE: float, dt_s: float) -> None:
        """Integrate over dt_s with (beta_c, dE) held (zero-order hold): one compiled call."""
        self.outside = self._k.step(self.buffer, beta_c, dE, dt_s)

    def state(self) -> np.ndarray:
        return np.array(self.x)


class CompiledSensorModel(SensorModel):
    """SensorModel with the per-sample work compiled (sim_bridge.plant.kernels.sensor.measure).

    `truth`: the array and offset of the plant state the model measures (the compiled integrator's
    buffer); a measure() given another state copies it first."""

    def __init__(self, spec, dt_s: float, seed: int, block_samples: int | None = None,
                 truth: tuple | None = None) -> None:
        super().__init__(spec, dt_s, seed, *(() if block_samples is None else (block_samples,)))
        warm_up()
        from sim_bridge.plant.kernels import sensor
        self._k = sensor
        lens = [len(r) for r in self._ring]
        sb = self.buffer = np.zeros(sensor.S_RINGS + sum(lens))
        sb[sensor.S_QUANTUM:sensor.S_QUANTUM + N_CHANNELS] = self._quantum
        sb[sensor.S_RING_AT:sensor.S_RING_AT + N_CHANNELS] = sensor.S_RINGS + np.concatenate(([0], np.cumsum(lens)[:-1]))
        sb[sensor.S_RING_N:sensor.S_RING_N + N_CHANNELS] = lens
        self.last = memoryview(sb[sensor.S_LAST:sensor.S_LAST + N_CHANNELS])
        self._truth_src = truth
        self._x_copy = np.zeros(7)

    def measure(self, x, step: int, out) -> None:
        """SensorModel.measure: a new step draws and measures (compiled), the same step repeats."""
        if step == self._last_step:
            self._write(out)
            return
        self._last_step = step
        if self._row >= self._block:
            self._draw_block()
        src = self._truth_src
        if src is not None and x is src[2]:
            arr, at = src[0], src[1]
        else:
            self._x_copy[:] = x[:7]
            arr, at = self._x_copy, 0
        self._k.measure(self.buffer, arr, at, self._noise, self._row, self._count)
        self._row += 1
        self._count += 1
        self._write(out)


class CompiledPlantSim(PlantSim):
    """PlantSim with a CompiledIntegrator and (with a sensor preset) a CompiledSensorModel; `sample` is one
    kernel call too (sim_bridge.plant.kernels.sensor.sample), then the eight values into the record."""

    kernels = "compiled"

    def __init__(self, params, x0, dt_s: float, suite: str = "full", substeps: int = 1, sensor_spec=None,
                 sensor_seed: int = 1, u0=None, actuators=None) -> None:
        super().__init__(params, x0, dt_s, suite, substeps, None, u0, actuators)
        ref = self.integ
        self.integ = CompiledIntegrator(params, x0, substeps, actuators, ref.servo[0] if ref.servo else 0.0,
                                        self.h0_ft, self.V0_fps)
        from sim_bridge.plant.kernels import rk4, sensor
        if sensor_spec is not None:
            self.sensor_model = CompiledSensorModel(sensor_spec, dt_s, sensor_seed,
                                                    truth=(self.integ.buffer, rk4.B_X, self.integ.x))
        self._k_sample = sensor.sample
        self._dt_us = int(round(dt_s * 1e6))          # PlantSim.t_us's factor
        self._out = memoryview(self.integ.buffer[rk4.B_OUT:rk4.B_OUT + 8])
        self._no_sensor, self._no_noise = np.zeros(0), np.zeros((1, N_CHANNELS))

    def sample(self, out) -> None:
        """PlantSim.sample: the sensor sample of the present state, one compiled call."""
        k = self.step_index
        out.step, out.t_us, out.valid, out.plant_flags = k, k * self._dt_us, self.valid_mask, self.flags
        sm = self.sensor_model
        b = self.integ.buffer
        if sm is None:
            self._k_sample(b, self._no_sensor, self._no_noise, 0, 0, 0, self.elevator_rad, self.beta_c, self.valid_mask)
        else:
            new = k != sm._last_step                   # SensorModel.measure: a repeated step draws nothing
            if new:
                sm._last_step = k
                if sm._row >= sm._block:
                    sm._draw_block()
            self._k_sample(b, sm.buffer, sm._noise, sm._row, sm._count, new, self.elevator_rad, self.beta_c,
                           self.valid_mask)
            if new:
                sm._row += 1
                sm._count += 1
        v = self._out
        out.V_fps, out.h_ft, out.gamma_rad, out.alpha_rad = v[0], v[1], v[2], v[3]
        out.q_radps, out.theta_rad, out.elevator_applied_rad, out.throttle_applied = v[4], v[5], v[6], v[7]

    def diverged(self) -> str:
        """PlantSim.diverged, from the envelope test of the last step's kernel."""
        return "" if not self.integ.outside else self._violated_limit()
