"""The compiled plant (sim_bridge.plant.kernels) against the reference, to the bit.

Tolerance: none. The kernels are transcriptions of model.rhs / forces, integrator.rk4_step(_servo),
actuators.servo_rhs and SensorModel.measure, the same operations in the same order; numba compiles
without fastmath (no reassociation, no fused multiply-add) and calls the same libm sin and cos as
CPython's math module; the sensor noise is drawn by the reference's own code (the same numpy
Generator, the same blocks). So every sample and every state is the reference's float for float.
"""
import dataclasses
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fcs.icd.wire_units import quantise_command, quantise_sensor
from fcs.law.flight_computer import FlightComputer
from fcs.law.records import ActuatorCommand, SensorSample
from kernel_modes import with_kernels
from sim_bridge.plant.actuators import PRESETS as ACTUATORS, ActuatorSpec
from sim_bridge.plant.integrator import PlantIntegrator
from sim_bridge.plant.kernels.plant_sim import CompiledIntegrator, CompiledPlantSim, CompiledSensorModel
from sim_bridge.plant.params import PRESETS as PLANTS
from sim_bridge.plant.plant_sim import make_plant
from sim_bridge.plant.scenario import builtin_names
from sim_bridge.plant.sensors import REALISTIC, SensorModel
from sim_bridge.plant.trim import trim

import pytest

VARIANTS = {
    "substeps-3": ("real-step", {"plant_substeps": 3}),
    "limit-without-servo": ("fig6", {"actuators": {"elevator_limit_deg": 2.0, "throttle_max": 0.3}}),
    "ins-pitch": ("real-step", {"sensors": {"suite": "air-data+ins"}}),
    "plant-limits": ("fig3", {"plant": {"limit_actuators": True, "throttle_max": 0.5}}),
}


def fly_both_plants(sc):
    """The reference closed loop (reference law, reference plant); the compiled plant gets the same commands.
    Every sample and state must be equal."""
    pr = make_plant(dataclasses.replace(sc.plant_side, plant_kernels="reference"))
    pc = make_plant(sc.plant_side)
    assert isinstance(pc, CompiledPlantSim) and not isinstance(pr, CompiledPlantSim)
    fc = FlightComputer(sc.fcs, sc.schedule)
    s1, s2, wire, cmd = SensorSample(), SensorSample(), SensorSample(), ActuatorCommand()
    for k in range(sc.n_steps):
        pr.sample(s1)
        pc.sample(s2)
        for name in SensorSample.__slots__:
            assert getattr(s1, name) == getattr(s2, name), (k, name)
        quantise_sensor(s1, wire)
        quantise_command(fc.step(wire, k), cmd)
        fc.estimator_task(k)
        pr.apply(cmd)
        pc.apply(cmd)
        pr.advance()
        pc.advance()
        assert list(pr.integ.x) == list(pc.integ.x), k
        assert (pr.integ.servo is None and pc.integ.servo is None) or list(pr.integ.servo) == list(pc.integ.servo)
        assert pr.diverged() == pc.diverged()
        if pr.diverged():
            break
    return k


@pytest.mark.parametrize("name", builtin_names())
def test_each_builtin_scenario_is_the_reference_plant_to_the_bit(name):
    fly_both_plants(with_kernels(name, duration_s=1.0))


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_the_variants_are_the_reference_plant_to_the_bit(variant):
    name, tables = VARIANTS[variant]
    fly_both_plants(with_kernels(name, duration_s=1.0, **tables))


@pytest.mark.slow
def test_a_diverging_run_stops_at_the_same_step_for_the_same_reason():
    """The model-form SMO in the loop on the corner plant (ERRATA E16: it diverges at 22 s): both plants
    leave the envelope at the same step, for the same reason."""
    sc = with_kernels("fig6", duration_s=25.0, fcs={"estimator": "smo-model"})
    k = fly_both_plants(sc)
    assert k < sc.n_steps - 1


_SPECS = st.sampled_from([ActuatorSpec(), ACTUATORS["realistic"],
                          ActuatorSpec(elevator_limit_rad=0.05, throttle_min=0.1, throttle_max=0.9),
                          ActuatorSpec(servo_wn_radps=30.0, servo_zeta=1.2, elevator_rate_limit_radps=0.2)])


@settings(max_examples=40, deadline=None)
@given(spec=_SPECS, plant=st.sampled_from(sorted(PLANTS)), substeps=st.integers(1, 3),
       dV=st.floats(-500, 500), dalpha=st.floats(-0.05, 0.05), q=st.floats(-0.3, 0.3),
       beta=st.floats(0.0, 1.6), beta_c=st.floats(-0.5, 2.5), dE=st.floats(-0.8, 0.8))
def test_one_step_from_any_state_and_command_is_the_reference_to_the_bit(spec, plant, substeps, dV, dalpha, q, beta,
                                                                         beta_c, dE):
    """Including the thrust law's branch at beta = 1, clamped commands, the servo's rate limit."""
    p = PLANTS[plant]
    x0 = trim(p).state()
    x0[0] += dV
    x0[3] += dalpha
    x0[4] = q
    x0[5] = beta
    ref = PlantIntegrator(p, x0, substeps, spec, 0.01)
    cmp = CompiledIntegrator(p, x0, substeps, spec, 0.01)
    for _ in range(3):
        ref.step(beta_c, dE, 0.001)
        cmp.step(beta_c, dE, 0.001)
    assert list(ref.x) == list(cmp.x)
    assert ref.servo is None and cmp.servo is None or list(ref.servo) == list(cmp.servo)
    assert ref.applied_elevator_rad(dE) == cmp.applied_elevator_rad(dE)


def test_the_sensor_model_is_the_reference_to_the_bit_across_blocks_and_repeats():
    rng = np.random.default_rng(3)
    for block in (7, 1024):
        ref = SensorModel(REALISTIC, 0.001, seed=5, block_samples=block)
        cmp = CompiledSensorModel(REALISTIC, 0.001, seed=5, block_samples=block)
        a, b = SensorSample(), SensorSample()
        x = [15060.0, 110000.0, 0.0, 0.03, 0.0, 0.18, 0.0]
        for k in range(300):
            x = [v + d for v, d in zip(x, rng.normal(0.0, [0.1, 1.0, 1e-5, 1e-4, 1e-4, 0.0, 0.0]))]
            step = k - (k % 5 == 4)          # every fifth call repeats the step before (no new draw)
            ref.measure(x, step, a)
            cmp.measure(x, step, b)
            assert [getattr(a, n) for n in ("V_fps", "h_ft", "gamma_rad", "alpha_rad", "q_radps", "theta_rad")] == \
                   [getattr(b, n) for n in ("V_fps", "h_ft", "gamma_rad", "alpha_rad", "q_radps", "theta_rad")], k
        assert ref.samples_taken == cmp.samples_taken
        assert not math.isnan(b.h_ft)
