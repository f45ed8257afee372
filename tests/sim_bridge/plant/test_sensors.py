"""Sensor model (sim_bridge.plant.sensors): noise, bias, quantisation and delay statistics of long runs,
determinism by seed, input checking, presets and the plant's use of the model."""
import gc
import math
import tracemalloc

import numpy as np
import pytest

from fcs.law.records import SensorSample
from sim_bridge.plant.plant_sim import PlantSim
from sim_bridge.plant.plant_sim import make_plant
from sim_bridge.tools.scenario import load_scenario
from sim_bridge.plant.sensors import (CHANNELS, REALISTIC, ChannelSpec, SensorModel, SensorSpec,
                                make_sensor_model)

N = 40_000


def truth_states(n: int, seed: int = 7) -> np.ndarray:
    """A wandering plant state (V, h, gamma, alpha, q, beta, beta_dot) per row: random walks, so a
    wrong delay shows up as extra error variance."""
    rng = np.random.default_rng(seed)
    x = np.empty((n, 7))
    x[:, 0] = 15060.0 + np.cumsum(rng.normal(0, 0.5, n))
    x[:, 1] = 110000.0 + np.cumsum(rng.normal(0, 2.0, n))
    x[:, 2] = np.cumsum(rng.normal(0, 2e-5, n))
    x[:, 3] = 0.03 + np.cumsum(rng.normal(0, 2e-4, n))
    x[:, 4] = np.cumsum(rng.normal(0, 1e-3, n))
    x[:, 5] = 0.176
    x[:, 6] = 0.0
    return x


def channel_truth(x: np.ndarray) -> np.ndarray:
    """Per-channel truth in CHANNELS order (theta = alpha + gamma)."""
    return np.column_stack([x[:, 0], x[:, 1], x[:, 2], x[:, 3], x[:, 4], x[:, 3] + x[:, 2]])


def measure_all(model: SensorModel, x: np.ndarray) -> np.ndarray:
    s = SensorSample()
    out = np.empty((len(x), len(CHANNELS)))
    for k in range(len(x)):
        model.measure(x[k].tolist(), k, s)
        out[k] = (s.V_fps, s.h_ft, s.gamma_rad, s.alpha_rad, s.q_radps, s.theta_rad)
    return out


SPEC = SensorSpec(
    V_fps=ChannelSpec(noise_sigma=0.3, bias=1.0, quantum=0.0, delay_samples=20),
    h_ft=ChannelSpec(noise_sigma=2.0, bias=-5.0, quantum=0.0, delay_samples=3),
    gamma_rad=ChannelSpec(noise_sigma=1e-5, bias=2e-5, quantum=0.0, delay_samples=0),
    alpha_rad=ChannelSpec(noise_sigma=1.7e-3, bias=3.5e-3, quantum=0.0, delay_samples=11),
    q_radps=ChannelSpec(noise_sigma=1.4e-3, bias=4.8e-5, quantum=0.0, delay_samples=2),
    theta_rad=ChannelSpec(noise_sigma=1.7e-4, bias=8.7e-4, quantum=0.0, delay_samples=5),
)


@pytest.fixture(scope="module")
def long_run():
    x = truth_states(N)
    return x, channel_truth(x), measure_all(SensorModel(SPEC, 0.001, seed=3), x)


@pytest.mark.parametrize("c", range(len(CHANNELS)), ids=CHANNELS)
def test_noise_and_bias_statistics_match_the_spec(long_run, c):
    _, tr, meas = long_run
    ch = SPEC.channels()[c]
    d = ch.delay_samples
    err = meas[d:, c] - tr[: N - d, c]
    n = len(err)
    assert abs(err.mean() - ch.bias) < 5.0 * ch.noise_sigma / math.sqrt(n)
    assert err.std() == pytest.approx(ch.noise_sigma, rel=0.03)
    # white: neighbouring samples uncorrelated
    e = err - err.mean()
    assert abs(np.dot(e[1:], e[:-1]) / np.dot(e, e)) < 5.0 / math.sqrt(n)


@pytest.mark.parametrize("c", range(len(CHANNELS)), ids=CHANNELS)
def test_delay_estimated_from_the_data_matches_the_spec(long_run, c):
    _, tr, meas = long_run
    d_true = SPEC.channels()[c].delay_samples
    lags = range(0, 31)
    var = [np.var(meas[30:, c] - tr[30 - lag: N - lag, c]) for lag in lags]
    assert int(np.argmin(var)) == d_true


def test_noise_free_delay_is_exact_and_starts_from_the_first_sample():
    spec = SensorSpec(V_fps=ChannelSpec(delay_samples=4), h_ft=ChannelSpec(bias=2.5, delay_samples=1))
    x = truth_states(50)
    meas = measure_all(SensorModel(spec, 0.001, seed=0), x)
    tr = channel_truth(x)
    np.testing.assert_array_equal(meas[4:, 0], tr[:-4, 0])
    np.testing.assert_array_equal(meas[:4, 0], np.full(4, tr[0, 0]))   # ring pre-filled with truth(0)
    np.testing.assert_allclose(meas[1:, 1], tr[:-1, 1] + 2.5, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(meas[:, 2], tr[:, 2])                  # untouched channel = truth


def test_quantisation_steps_and_added_variance():
    q = 0.1
    spec = SensorSpec(h_ft=ChannelSpec(quantum=q), V_fps=ChannelSpec(noise_sigma=0.05, quantum=q))
    x = truth_states(N)
    meas = measure_all(SensorModel(spec, 0.001, seed=11), x)
    tr = channel_truth(x)
    steps = meas[:, 1] / q
    np.testing.assert_allclose(steps, np.round(steps), rtol=0, atol=1e-6)   # on the grid
    assert np.max(np.abs(meas[:, 1] - tr[:, 1])) <= q / 2 + 1e-9
    err_V = meas[:, 0] - tr[:, 0]
    assert np.var(err_V) == pytest.approx(0.05 ** 2 + q ** 2 / 12, rel=0.04)


def test_same_seed_same_samples_other_seed_other_samples():
    x = truth_states(3000)
    a = measure_all(SensorModel(REALISTIC, 0.001, seed=5), x)
    b = measure_all(SensorModel(REALISTIC, 0.001, seed=5), x)
    c = measure_all(SensorModel(REALISTIC, 0.001, seed=6), x)
    np.testing.assert_array_equal(a, b)
    assert np.mean(a != c) > 0.9
    # block size is an implementation detail: the samples do not depend on it
    d = measure_all(SensorModel(REALISTIC, 0.001, seed=5, block_samples=7), x)
    np.testing.assert_array_equal(a, d)


def test_one_channel_figures_do_not_shift_another_channels_noise():
    x = truth_states(2000)
    base = measure_all(SensorModel(REALISTIC, 0.001, seed=2), x)
    louder = SensorSpec(**{**{n: getattr(REALISTIC, n) for n in CHANNELS},
                           "V_fps": ChannelSpec(noise_sigma=5.0)})
    other = measure_all(SensorModel(louder, 0.001, seed=2), x)
    np.testing.assert_array_equal(base[:, 1:], other[:, 1:])


def test_repeated_step_repeats_the_sample_without_a_new_draw():
    m = SensorModel(REALISTIC, 0.001, seed=1)
    x = truth_states(3)
    s1, s2 = SensorSample(), SensorSample()
    m.measure(x[0].tolist(), 0, s1)
    m.measure(x[1].tolist(), 0, s2)      # same step again: same values
    assert (s1.V_fps, s1.h_ft, s1.q_radps) == (s2.V_fps, s2.h_ft, s2.q_radps)
    assert m.samples_taken == 1


@pytest.mark.parametrize("bad", [
    ChannelSpec(noise_sigma=-1.0), ChannelSpec(quantum=-0.1), ChannelSpec(bias=float("nan")),
    ChannelSpec(delay_samples=-1), ChannelSpec(delay_samples=2.5), ChannelSpec(delay_samples=10**6),
    ChannelSpec(noise_sigma=True),
])
def test_bad_channel_spec_is_refused(bad):
    with pytest.raises(ValueError, match="sensor h_ft"):
        SensorModel(SensorSpec(h_ft=bad), 0.001, seed=1)


def test_bad_seed_dt_and_preset_are_refused():
    for seed in (-1, 1.5, True):
        with pytest.raises(ValueError, match="seed"):
            SensorModel(REALISTIC, 0.001, seed)
    with pytest.raises(ValueError, match="dt_s"):
        SensorModel(REALISTIC, 0.0, 1)
    with pytest.raises(ValueError, match="unknown sensor preset"):
        make_sensor_model("perfect", 0.001, 1)
    assert make_sensor_model("ideal", 0.001, 1) is None
    assert isinstance(make_sensor_model("realistic", 0.001, 1), SensorModel)


def test_realistic_scenario_plant_measures_noisy_channels_of_its_suite():
    sc = load_scenario("fig6", sensors={"preset": "realistic", "suite": "air-data", "seed": 4}, duration_s=1.0)
    plant = make_plant(sc)
    assert isinstance(plant.sensor_model, SensorModel)
    s = SensorSample()
    errs = []
    for _ in range(200):
        plant.sample(s)
        x = plant.integ.x
        errs.append(s.h_ft - x[1])
        assert s.alpha_rad == 0.0 and s.gamma_rad == 0.0 and s.theta_rad == 0.0   # not in the suite
        plant.advance()
    errs = np.array(errs)
    assert 1.0 < np.std(errs) < 3.5 and 2.0 < np.mean(errs) < 8.0    # 2 ft noise, 5 ft bias


def test_ideal_plant_passes_truth_through():
    sc = load_scenario("fig6", duration_s=1.0)
    plant = PlantSim(sc.plant, sc.initial_state(), sc.dt_s, "full", 1, make_sensor_model("ideal", sc.dt_s, 1))
    s = SensorSample()
    plant.sample(s)
    assert s.h_ft == plant.integ.x[1] and s.alpha_rad == plant.integ.x[3]


def test_measure_does_not_allocate_per_sample():
    m = SensorModel(REALISTIC, 0.001, seed=1, block_samples=256)
    x = [15060.0, 110000.0, 0.0, 0.03, 0.0, 0.176, 0.0]
    s = SensorSample()

    def run(n, k0):
        for k in range(k0, k0 + n):
            m.measure(x, k, s)

    run(1000, 0)
    gc.collect()
    tracemalloc.start()
    before, _ = tracemalloc.get_traced_memory()
    run(10_000, 1000)      # includes 39 block redraws
    gc.collect()
    after, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert after - before < 2000
