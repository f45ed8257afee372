"""In-process closed loop: plant RK4 and the flight computer at a fixed step, zero-order hold.

Each step k: the plant's sensor sample at t_k crosses a simulated wire (SI float32, the same
functions as the MAVLink edge, fcs.link.wire_units), the flight computer computes its commands
for step k, the commands cross the wire back, and the plant integrates [t_k, t_k+1] with them
held. Because the quantisation is the wire's, a lockstep run over UDP reproduces this bit for bit.
Returns the time histories as numpy arrays; nothing is logged.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from fcs.flight_computer import FlightComputer
from fcs.io_types import ActuatorCommand, SensorSample
from fcs.link.wire_units import quantise_command, quantise_sensor
from fcs.recorder import FcsRecorder
from sim_bridge.history import History, merge_histories
from sim_bridge.plant_sim import PlantSim
from sim_bridge.scenario import Scenario
from sim_bridge.sensors import make_sensor_model


@dataclass
class RunResult:
    scenario: Scenario
    mode: str
    history: dict[str, np.ndarray]
    diverged: bool
    divergence_reason: str
    steps_run: int
    wall_s: float
    extra: dict = field(default_factory=dict)


def make_plant(sc: Scenario) -> PlantSim:
    sensor_model = make_sensor_model(sc.sensor_preset, sc.dt_s, sc.sensor_seed)
    return PlantSim(sc.plant, sc.initial_state(), sc.dt_s, sc.sensor_suite, sc.plant_substeps,
                    sensor_model, sc.initial_inputs(), sc.actuators)


def run_inprocess(sc: Scenario, quantise_wire: bool = True, wrap_estimator=None, after_step=None) -> RunResult:
    """Fly scenario `sc` in one process; stops early (diverged) if the plant leaves the envelope.

    wrap_estimator(estimator) -> estimator: e.g. a timing wrapper (sim_bridge.compare_run);
    after_step(k, plant, fc): called after the plant has integrated step k.
    The estimator's slow task (the UKF's correction) runs after the control step on the ticks the
    fcs executive would run it, so a lockstep run over UDP matches this loop.
    """
    plant = make_plant(sc)
    fc = FlightComputer(sc.fcs, sc.schedule)
    if wrap_estimator is not None:
        fc.estimator = wrap_estimator(fc.estimator)
    div, off = fc.estimator_task_divisor, fc.estimator_task_offset
    n = sc.n_steps
    hist = History(n)
    fcs_rec = FcsRecorder(n)
    truth, seen = SensorSample(), SensorSample()
    cmd_seen = ActuatorCommand()
    reason = ""
    t0 = time.perf_counter()
    k = 0
    for k in range(n):
        plant.sample(truth)
        if quantise_wire:
            quantise_sensor(truth, seen)
        else:
            seen.copy_from(truth)
        cmd = fc.step(seen, k)
        if div and k % div == off:
            fc.estimator_task(k)
        if quantise_wire:
            quantise_command(cmd, cmd_seen)
        else:
            cmd_seen.copy_from(cmd)
        hist.record_truth(k, k * sc.dt_s, plant.integ.x)
        hist.record_command(k, cmd_seen.elevator_rad, cmd_seen.throttle)
        fcs_rec.record(k, fc)
        plant.apply(cmd_seen)
        plant.advance()
        if after_step is not None:
            after_step(k, plant, fc)
        reason = plant.diverged()
        if reason:
            break
    wall = time.perf_counter() - t0
    return RunResult(sc, "inprocess", merge_histories(hist.result(), fcs_rec.result()), bool(reason), reason, k + 1, wall,
                     {"input_rejects": list(fc.input_rejects)})
