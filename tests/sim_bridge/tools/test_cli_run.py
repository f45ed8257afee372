"""`hsv run` in process: the run folder's files and keys; a diverging run exits non-zero and keeps what it had."""
import pytest
import json
import subprocess
import sys

import numpy as np

from hsv_harness import hsv

METRIC_KEYS = ("scenario", "mode", "diverged", "altitude_settling_time_s", "altitude_overshoot_ft",
               "altitude_final_error_ft", "altitude_max_deviation_ft", "speed_settling_time_s",
               "speed_final_error_fps", "speed_max_deviation_fps", "elevator_max_abs_deg", "throttle_max",
               "throttle_min", "gamma_est_rmse_deg", "alpha_est_rmse_deg")
HISTORY_KEYS = ("t_s", "h_ft", "V_fps", "gamma_rad", "alpha_rad", "q_radps", "elevator_rad", "throttle",
                "h_cmd_ft", "V_cmd_fps", "gamma_est_rad", "alpha_est_rad")


@pytest.mark.process
def test_inprocess_run_writes_metrics_history_and_the_paper_style_plot(tmp_path):
    hsv("run", "--scenario", "fig6", "--mode", "inprocess", "--duration", "6", "--out", str(tmp_path))
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert all(k in m for k in METRIC_KEYS), [k for k in METRIC_KEYS if k not in m]
    assert m["scenario"] == "fig6" and m["mode"] == "inprocess" and m["diverged"] is False
    with np.load(tmp_path / "history.npz") as z:
        assert all(k in z.files for k in HISTORY_KEYS)
        assert len(z["t_s"]) == 6000 and z["t_s"][1] - z["t_s"][0] == 0.001
    assert (tmp_path / "fig6.png").stat().st_size > 50_000
    assert "alpha_deg = 1.5" in (tmp_path / "scenario.toml").read_text()


@pytest.mark.process
def test_a_diverging_run_says_so_exits_3_and_keeps_what_it_had(tmp_path):
    scen = tmp_path / "model_form.toml"
    scen.write_text('name = "model-form-corner"\nduration_s = 40.0\n[plant]\npreset = "paper-corner"\n'
                    '[initial]\nalpha_deg = 1.5\n[commands]\naltitude_steps = [[0.0, 2000.0]]\n'
                    '[fcs]\nestimator = "smo-model"\n')
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "run", "--scenario", str(scen), "--out",
                        str(tmp_path / "run")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 3, r.stderr
    assert "diverged" in r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["diverged"] is True and m["divergence_reason"] and 15.0 < m["duration_s"] < 40.0
    with np.load(tmp_path / "run" / "history.npz") as z:
        assert len(z["t_s"]) == m["steps"] and np.all(np.isfinite(z["h_ft"]))


def test_every_option_of_both_processes_and_of_hsv_is_documented():
    from fcs.app.options import build_parser as fcs_parser
    from sim_bridge.tools.cli.main import build_parser as hsv_parser
    from sim_bridge.app.options import build_parser as plant_parser
    parsers = [fcs_parser(), plant_parser()]
    top = hsv_parser()
    sub = next(a for a in top._actions if a.__class__.__name__ == "_SubParsersAction")
    parsers += list(sub.choices.values())
    for p in parsers:
        for action in p._actions:
            if action.option_strings and action.dest != "help":
                assert action.help and len(action.help) > 10, (p.prog, action.option_strings)
