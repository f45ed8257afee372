"""The flight computer's sensor datasheet and actuator figures (fcs.law.hardware): presets, the hints a
scenario's plant-side tables give, explicit mismatches, and the UKF tuning derived from the datasheet
inside the law (fcs.law.estimation.ukf_tuning), the same in every mode."""
import dataclasses
import math

import pytest

from fcs.law.config import FcsConfig, load_config
from fcs.law.estimation.ukf import UKFEstimator
from fcs.law.estimation.ukf_tuning import NOISY_BLEND_S, ukf_tuning
from fcs.law.hardware import DATASHEETS
from fcs.law.mission import mission_from_dict
from fcs.law.values import ScenarioError
from sim_bridge.tools.scenario import load_scenario
from sim_bridge.plant.sensors import CHANNELS
from sim_bridge.plant.sensors import PRESETS as SENSOR_PRESETS

DEG = math.pi / 180.0


def test_the_realistic_datasheet_agrees_with_the_plants_realistic_sensors():
    """The figures are written twice (plant sensor model, flight computer datasheet): they must agree."""
    ds, spec = DATASHEETS["realistic"], SENSOR_PRESETS["realistic"]
    dt = 0.001     # the sensor model's delays are in samples of the 1 kHz loop
    for ch in CHANNELS:
        a, b = getattr(ds, ch), getattr(spec, ch)
        assert (a.noise_sigma, a.bias, a.quantum) == (b.noise_sigma, b.bias, b.quantum), ch
        assert a.delay_s == pytest.approx(b.delay_samples * dt), ch
    assert DATASHEETS["ideal"].is_ideal


def test_a_sensor_preset_brings_its_datasheet_and_an_explicit_one_may_disagree():
    base = {"name": "x", "sensors": {"preset": "realistic"}, "fcs": {"estimator": "ukf"}}
    assert mission_from_dict(base).fcs.datasheet == DATASHEETS["realistic"]
    ideal = mission_from_dict({**base, "fcs": {"estimator": "ukf", "datasheet": {"preset": "ideal"}}})
    assert ideal.fcs.datasheet.is_ideal                        # plant noisier than the datasheet: allowed
    noisier = mission_from_dict({**base, "fcs": {"estimator": "ukf", "datasheet": {"h_ft": {"noise_sigma": 6.0}}}})
    assert noisier.fcs.datasheet.h_ft.noise_sigma == 6.0 and noisier.fcs.datasheet.V_fps.bias == 1.0
    assert mission_from_dict({"name": "x", "fcs": {"estimator": "ukf"}}).fcs.datasheet.is_ideal


def test_the_actuator_table_brings_the_flight_computers_actuator_figures():
    m = mission_from_dict({"name": "x", "actuators": {"preset": "realistic", "elevator_limit_deg": 20.0}})
    a = m.fcs.actuators
    assert a.elevator_limit_rad == pytest.approx(20 * DEG) and a.elevator_rate_limit_radps == pytest.approx(60 * DEG)
    assert a.throttle_max == 1.0 and m.fcs.dsc_law == "limit-aware"
    own = mission_from_dict({"name": "x", "actuators": {"preset": "realistic"},
                             "fcs": {"actuators": {"preset": "ideal"}}})
    assert own.fcs.actuators.is_ideal and own.fcs.dsc_law == "paper"
    with pytest.raises(ScenarioError, match="actuators.elevator_limit_deg"):
        mission_from_dict({"name": "x", "actuators": {"elevator_limit_deg": "big"}})


@pytest.mark.parametrize("over, key", [
    ({"datasheet": {"preset": "premium"}}, "datasheet.preset"),
    ({"datasheet": {"h_ft": {"noise_sigma": -1.0}}}, "datasheet.h_ft.noise_sigma"),
    ({"datasheet": {"q_radps": {"delay_s": 3.0}}}, "datasheet.q_radps.delay_s"),
    ({"actuators": {"elevator_rate_limit_radps": 0.0}}, "actuators.elevator_rate_limit_radps"),
    ({"actuators": {"servo_wn_radps": 0.5}}, "actuators.servo_wn_radps"),
    ({"actuators": {"throttle_min": 1.0, "throttle_max": 0.5}}, "actuators.throttle_min"),
    ({"guidance": {"law": "pursuit"}}, "guidance.law"),
    ({"dsc": {"law": "lqr"}}, "dsc.law"),
    ({"dsc": {"cf": {"wn2_radps": 900.0}}}, "dsc.cf.wn2_radps"),
])
def test_bad_flight_computer_hardware_figures_are_refused_naming_the_key(over, key):
    from fcs.law.config import ConfigError
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(over)


def test_the_ukf_tuning_follows_the_datasheet():
    ideal = FcsConfig(estimator="ukf")
    assert ukf_tuning(ideal) is ideal.ukf                       # the paper configuration: unchanged
    real = dataclasses.replace(ideal, datasheet=DATASHEETS["realistic"])
    u = ukf_tuning(real)
    assert u.sigma_V_fps == pytest.approx(math.sqrt(0.3 ** 2 + 0.05 ** 2 / 12))
    assert u.sigma_theta_rad == pytest.approx(math.sqrt((0.01 * DEG) ** 2 + 1e-5 ** 2 / 12))
    assert u.bias_gyro_sigma_radps == pytest.approx(4.8e-5) and u.delay_h_s == pytest.approx(0.02)
    assert u.use_measured_q is False and u.blend_time_s == NOISY_BLEND_S
    floors = dataclasses.replace(real, ukf=dataclasses.replace(real.ukf, sigma_h_ft=9.0, delay_h_s=0.01))
    assert ukf_tuning(floors).sigma_h_ft == 9.0 and ukf_tuning(floors).delay_h_s == pytest.approx(0.03)
    assert UKFEstimator(real).tuning == u                       # what the estimator is built with


def test_every_path_that_builds_a_flight_computer_gets_the_datasheets_tuning():
    """In process (the scenario), the fcs process and by-hand processes (fcs.law.mission from the same
    file) and compare-observers (its scenario builder) all build the UKF from the same config."""
    from fcs.law.mission import load_mission
    from sim_bridge.tools.compare.run import build_scenario
    from sim_bridge.tools.scenario import scenario_path
    sc = load_scenario("real-step")
    mission = load_mission(scenario_path("real-step"))
    cmp = build_scenario("fig6", "paper-corner", "ukf", "realistic", 1.0)
    tunings = [UKFEstimator(c).tuning for c in (sc.fcs, mission.fcs, cmp.fcs)]
    assert tunings[0] == tunings[1] == tunings[2] != FcsConfig().ukf
