"""The plant's actuator model (sim_bridge.plant.actuators): servo states in the RK4 step, limits, presets,
the applied positions reported back, and refused figures."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fcs.law.hardware import ACTUATORS
from fcs.law.records import ActuatorCommand, SensorSample
from sim_bridge.plant import actuators as act
from sim_bridge.plant.integrator import PlantIntegrator
from sim_bridge.plant.model import coeffs, rhs
from sim_bridge.plant.params import PRESETS
from sim_bridge.plant.plant_sim import PlantSim
from sim_bridge.tools.scenario import ScenarioError, load_scenario
from sim_bridge.plant.trim import trim

DEG = math.pi / 180.0
REAL = act.PRESETS["realistic"]


def test_a_small_step_follows_the_second_order_servo():
    """Unsaturated: dE'' = wn^2 (u - dE) - 2 zeta wn dE' exactly (checked against solve_ivp)."""
    s = act.Coeffs(REAL)
    e, ed, u = 0.0, 0.0, 0.2 * DEG        # 0.2 deg: the rate demand stays below 60 deg/s
    h = 1e-4
    out = []
    for k in range(2000):
        # plain RK4 on the servo alone
        k1 = act.servo_rhs(e, ed, u, s)
        k2 = act.servo_rhs(e + h / 2 * k1[0], ed + h / 2 * k1[1], u, s)
        k3 = act.servo_rhs(e + h / 2 * k2[0], ed + h / 2 * k2[1], u, s)
        k4 = act.servo_rhs(e + h * k3[0], ed + h * k3[1], u, s)
        e += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        ed += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        out.append(e)
    wn, z = REAL.servo_wn_radps, REAL.servo_zeta
    sol = solve_ivp(lambda t, x: [x[1], wn ** 2 * (u - x[0]) - 2 * z * wn * x[1]], (0, 0.2), [0, 0],
                    t_eval=np.arange(1, 2001) * h, rtol=1e-10, atol=1e-14)
    assert np.max(np.abs(np.array(out) - sol.y[0])) < 1e-9
    overshoot = max(out) / u - 1.0
    assert overshoot == pytest.approx(math.exp(-math.pi * z / math.sqrt(1 - z * z)), abs=2e-3)  # 4.6 %


def test_a_large_command_is_rate_limited_and_position_limited_inside_the_rk4_step():
    p = PRESETS["nominal"]
    x0 = trim(p).state()
    integ = PlantIntegrator(p, x0, 1, REAL, elevator0_rad=-0.4 * DEG)
    pos, rate = [], []
    for _ in range(1500):                        # 1.5 s of a +90 deg command
        integ.step(0.18, 90 * DEG, 0.001)
        pos.append(integ.servo[0])
        rate.append(integ.servo[1])
    assert max(abs(r) for r in rate) <= REAL.elevator_rate_limit_radps * (1 + 1e-12)
    assert max(abs(r) for r in rate) > 0.99 * REAL.elevator_rate_limit_radps
    assert pos[-1] == pytest.approx(30 * DEG, abs=1e-4)          # held at the position limit
    assert 0.0 < max(pos) - 30 * DEG < 0.15 * DEG               # the servo's overshoot into the limit
    # ramp at the rate limit: 30.4 deg at 60 deg/s takes about 0.51 s
    t_half = next(k for k, v in enumerate(pos) if v > 15 * DEG) * 0.001
    assert 0.24 < t_half < 0.28


def test_the_airframe_sees_the_servo_deflection_of_each_rk4_stage():
    """A lagging servo gives less pitch acceleration than the same command applied at once."""
    p = PRESETS["nominal"]
    x0 = trim(p).state()
    dE0 = trim(p).elevator_rad
    lag = PlantIntegrator(p, x0, 1, REAL, elevator0_rad=dE0)
    ideal = PlantIntegrator(p, x0)
    for _ in range(20):
        lag.step(trim(p).beta, dE0 + 1 * DEG, 0.001)
        ideal.step(trim(p).beta, dE0 + 1 * DEG, 0.001)
    assert 0 < lag.x[4] < 0.6 * ideal.x[4]
    # and with the servo settled, it agrees with the ideal integration of the deflection it applies
    c = coeffs(p)
    sol = solve_ivp(lambda t, x: rhs(*x, trim(p).beta, dE0, c), (0, 0.05), x0, rtol=1e-12, atol=1e-12)
    held = PlantIntegrator(p, x0, 1, REAL, elevator0_rad=dE0)
    for _ in range(50):
        held.step(trim(p).beta, dE0, 0.001)
    assert np.allclose(held.state(), sol.y[:, -1], rtol=1e-9, atol=1e-9)


def test_position_limit_without_a_servo_and_throttle_limits_clamp_the_held_commands():
    spec = act.actuator_spec("ideal", elevator_limit_deg=5.0, throttle_min=0.1, throttle_max=0.5)
    p = PRESETS["nominal"]
    x0 = trim(p).state()
    a, b = PlantIntegrator(p, x0, 1, spec), PlantIntegrator(p, x0)
    for _ in range(100):
        a.step(0.9, 20 * DEG, 0.001)
        b.step(0.5, 5 * DEG, 0.001)
    assert a.x == b.x
    assert a.applied_elevator_rad(20 * DEG) == 5 * DEG and a.limited_throttle(0.0) == 0.1


def test_the_sample_reports_the_applied_positions():
    sc = load_scenario("real-step", duration_s=1.0)
    plant = PlantSim(sc.plant, sc.initial_state(), sc.dt_s, "air-data", 1, None, sc.initial_inputs(), sc.actuators)
    cmd, s = ActuatorCommand(), SensorSample()
    cmd.elevator_rad, cmd.throttle = 40 * DEG, 1.7
    plant.apply(cmd)
    for _ in range(100):
        plant.advance()
    plant.sample(s)
    assert s.elevator_applied_rad == plant.integ.servo[0]
    assert 3 * DEG < s.elevator_applied_rad < 7 * DEG            # moving at about 60 deg/s
    assert s.throttle_applied == 1.0                              # the throttle limit


def test_ideal_actuators_keep_todays_plant():
    sc = load_scenario("fig2")
    assert sc.actuators.is_ideal and sc.actuator_preset == "ideal"
    plant = PlantSim(sc.plant, sc.initial_state(), sc.dt_s, "full", 1, None, sc.initial_inputs(), sc.actuators)
    assert plant.integ.ideal and plant.integ.servo is None


@pytest.mark.parametrize("table, key", [
    ({"elevator_rate_limit_degps": -10.0}, "actuators.elevator_rate_limit_degps"),
    ({"elevator_limit_deg": 0.0}, "actuators.elevator_limit_deg"),
    ({"preset": "realistic", "servo_wn_radps": 1.0}, "actuators.servo_wn_radps"),    # lag 1.4 s
    ({"preset": "realistic", "servo_zeta": 0.0}, "actuators.servo_zeta"),
    ({"elevator_rate_limit_degps": 60.0}, "actuators.elevator_rate_limit_degps"),  # no servo
    ({"throttle_min": 0.8, "throttle_max": 0.5}, "actuators.throttle_min"),
    ({"preset": "rubber"}, "actuators.preset"),
    ({"stroke_deg": 3.0}, "actuators.stroke_deg"),
    ({"elevator_limit_deg": "30"}, "actuators.elevator_limit_deg"),
])
def test_bad_actuator_figures_are_refused_naming_the_key(table, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load_scenario("fig6", actuators=table)


def test_the_flight_computers_actuator_figures_agree_with_the_plants_presets():
    for name, spec in act.PRESETS.items():
        known = ACTUATORS[name]
        for field, value in [("elevator_limit_rad", spec.elevator_limit_rad),
                             ("elevator_rate_limit_radps", spec.elevator_rate_limit_radps),
                             ("servo_wn_radps", spec.servo_wn_radps), ("throttle_min", spec.throttle_min),
                             ("throttle_max", spec.throttle_max)]:
            expect = getattr(known, field)
            if value is None:
                assert math.isinf(expect), (name, field)
            else:
                assert expect == pytest.approx(value, rel=1e-12), (name, field)
        assert known.servo_zeta == spec.servo_zeta
