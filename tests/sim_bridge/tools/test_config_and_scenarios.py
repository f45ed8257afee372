"""Bad configuration and scenario input is refused before anything runs, naming the key."""
import subprocess
import sys

import pytest

from fcs.law.config import ConfigError, FcsConfig, load_config, smo_euler_dt_limit_s
from sim_bridge.tools.scenario import ScenarioError, builtin_names, load_scenario


def test_paper_gains_are_the_defaults():
    c = FcsConfig()
    assert (c.pi.kp_per_fps, c.pi.ki_per_fps_s) == (0.6, 0.8)
    assert (c.dsc.alpha1, c.dsc.alpha2, c.dsc.alpha3, c.dsc.tau2_s, c.dsc.tau3_s) == (10, 3, 2, 0.005, 0.005)
    assert (c.smo.k_h, c.smo.k_q, c.smo.k_gamma, c.smo.k_alpha) == (1000, 0.1, 1, 1.52)
    assert (c.smo.eta1_ob, c.smo.eta2_ob, c.smo.eta3_ob, c.smo.eta4_ob) == (1.95, 1.5, 0.0001, 0.0082)
    assert c.guidance.k_hf_per_s == 0.15 and c.dsc.gf1.gain == 50.0 and c.smo.gammac.gain == 9000.0


@pytest.mark.parametrize("over, key", [
    ({"dsc": {"alpha1": -1.0}}, "dsc.alpha1"),
    ({"dsc": {"gf1": {"gain": 0.0}}}, "dsc.gf1.gain"),
    ({"pi": {"kp_per_fps": float("nan")}}, "pi.kp_per_fps"),
    ({"smo": {"k_hh": 1.0}}, "smo.k_hh"),
    ({"gains": {}}, "gains"),
    ({"dsc": {"alpha1": "ten"}}, "dsc.alpha1"),
    ({"estimator": "kalman"}, "estimator"),
    ({"dsc": {"gf3": {"centres_per_dim": 2.5}}}, "dsc.gf3.centres_per_dim"),
    ({"kernels": "fast"}, "kernels must be one of compiled, reference"),
    ({"kernels": 1}, "kernels"),
])
def test_bad_config_values_are_refused_naming_the_key(over, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(over)


def test_time_step_above_the_observer_stability_limit_is_refused():
    limit = smo_euler_dt_limit_s(FcsConfig().smo)
    assert 0.0014 < limit < 0.0016  # ERRATA E14: explicit Euler unstable above about 1.5 ms
    with pytest.raises(ConfigError, match="dt_s"):
        load_config({"estimator": "smo-nn", "dt_s": 0.002})
    load_config({"estimator": "truth", "dt_s": 0.002})  # no observer, no limit


def test_builtin_scenarios_are_the_six_figures():
    # the six figures, plus the real-airframe set of the airframe issue (tests/sim_bridge/tools/test_real_airframe_modes.py)
    assert [n for n in builtin_names() if n.startswith("fig")] == ["fig2", "fig3", "fig4", "fig5", "fig6", "fig7"]
    fig6 = load_scenario("fig6")
    assert fig6.plant_preset == "paper-corner" and fig6.fcs.estimator == "smo-nn"
    assert fig6.initial_offsets == {"alpha_deg": 1.5} and fig6.duration_s == 60.0
    assert load_scenario("fig3").schedule.speed_steps == ((0.0, 100.0),)


def test_unknown_scenario_is_refused():
    with pytest.raises(ScenarioError, match="unknown scenario 'fig9'"):
        load_scenario("fig9")


@pytest.mark.parametrize("text, key", [
    ('name = "x"\nduration = 5\n', "duration"),
    ('name = "x"\n[plant]\npreset = "nominal"\ndm = 5.0\n', "plant"),
    ('name = "x"\n[plant]\nmass = 1.0\n', "plant.mass"),
    ('name = "x"\n[commands]\naltitude_steps = [[0.0]]\n', "commands.altitude_steps"),
    ('name = "x"\n[fcs.dsc]\nalpha2 = -3.0\n', "dsc.alpha2"),
    ('name = "x"\n[fcs]\nestimator = "smo-nn"\ndt_s = 0.002\n', "dt_s"),
    ('name = "x"\ndt_s = -0.001\n', "dt_s"),
    ('name = "x"\n[initial]\nbeta = 0.3\n', "initial.beta"),
    ('name = "x"\n[sensors]\npreset = "noisy"\n', "sensors.preset"),
    ('name = "x"\n[fcs]\nestimator = "truth"\n[sensors]\nsuite = "air-data"\n', "sensors.suite"),
    ('name = [1\n', "cannot parse"),
    ('name = "x"\n[fcs]\nkernels = "numba"\n', "fcs: kernels must be one of compiled, reference"),
    ('name = "x"\n[plant]\nkernels = "C"\n', "plant.kernels must be one of compiled, reference"),
])
def test_bad_scenario_files_are_refused_naming_the_key(tmp_path, text, key):
    p = tmp_path / "mine.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.").replace("[", r"\[")):
        load_scenario(str(p))


@pytest.mark.process
def test_cli_refuses_bad_input_before_running(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('name = "bad"\n[fcs.smo]\nk_h = -1000.0\n')
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "run", "--scenario", str(p),
                        "--out", str(out)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "smo.k_h" in r.stderr
    assert not out.exists() or not any(out.iterdir())


def test_user_scenario_file_runs(tmp_path):
    p = tmp_path / "mine.toml"
    p.write_text('name = "mine"\nduration_s = 2.0\n[plant]\npreset = "nominal"\ndrho = 0.05\n'
                 '[commands]\naltitude_steps = [[0.5, 500.0]]\nspeed_steps = [[1.0, -20.0]]\n'
                 '[initial]\nq_degps = 0.1\n')
    sc = load_scenario(str(p))
    assert sc.plant.drho == 0.05 and sc.schedule.h_cmd_ft(0.4) == 110000.0 and sc.schedule.h_cmd_ft(0.5) == 110500.0
    assert sc.initial_state()[4] == pytest.approx(0.1 * 3.141592653589793 / 180)
