"""Strict input (issue 14): every input case an independent tester found is refused before anything runs.

Each case goes through `hsv run` as a user would type it (its main, in this process: a refused run must
never start a process, and the suite's guard fails any test that tries): exit 2, the key or option named,
and nothing written - no run folder, no key. The processes themselves refuse the same options on their
own command line (exit 2, their --run-dir never created).
"""
from __future__ import annotations

import signal

import pytest

from sim_bridge.tools.cli.main import main as hsv_main

NESTED = "[" * 2000 + "]" * 2000


def _scenario(tmp_path, body: str) -> str:
    p = tmp_path / "case.toml"
    p.write_text(body)
    return str(p)


CASES = [
    # (case, scenario body or None for fig2, extra hsv arguments, what the message must name)
    ("sensor timeout nan", None, ["--fcs-arg=--sensor-timeout-ms=nan"], "--sensor-timeout-ms"),
    ("failsafe timeout nan", None, ["--plant-arg=--failsafe-timeout-ms=nan"], "--failsafe-timeout-ms"),
    ("negative failsafe grace", None, ["--plant-arg=--failsafe-grace-ms=-1"], "--failsafe-grace-ms"),
    ("negative spin margin (fcs)", None, ["--fcs-arg=--spin-margin-us=-1"], "--spin-margin-us"),
    ("negative spin margin (plant)", None, ["--plant-arg=--spin-margin-us=-300"], "--spin-margin-us"),
    ("phase nan", None, ["--fcs-arg=--phase-us=nan"], "--phase-us"),
    ("telemetry rate 7", None, ["--telemetry-rate", "7"], "--telemetry-rate"),
    ("control budget beyond the period", None, ["--fcs-arg=--control-budget-us=1500"], "--control-budget-us"),
    ("ground-station rate 7", None, ["--plant-arg=--gcs-port=14551", "--plant-arg=--gcs-rate-hz=7"],
     "--gcs-rate-hz"),
    ("dt 1e-300", 'name = "x"\ndt_s = 1e-300\n', [], "dt_s"),
    ("dt 1e-7", 'name = "x"\ndt_s = 1e-7\n', [], "dt_s"),
    ("dt 0.0007", 'name = "x"\ndt_s = 0.0007\n', [], "dt_s"),
    ("altitude step 1e308", 'name = "x"\n[commands]\naltitude_steps = [[1.0, 1e308]]\n', [],
     "commands.altitude_steps[0].size"),
    ("h_ft 1e300", 'name = "x"\n[initial]\nh_ft = 1e300\n', [], "initial.h_ft"),
    ("kp 1e308", 'name = "x"\n[fcs.pi]\nkp_per_fps = 1e308\n', [], "pi.kp_per_fps"),
    ("deeply nested arrays", f'name = "x"\nv = {NESTED}\n', [], "nested deeper than"),
    ("name leaving the run folder", 'name = "../../pwned"\n', [], "name must be"),
    ("name with a slash", 'name = "a/b"\n', [], "name must be"),
]


@pytest.mark.parametrize("case, body, extra, named", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_each_input_case_is_refused_with_exit_2_naming_it_and_nothing_written(tmp_path, capsys, monkeypatch,
                                                                              case, body, extra, named, mode):
    monkeypatch.chdir(tmp_path)  # a default run folder would go to ./logs: it must not appear either
    scenario = "fig2" if body is None else _scenario(tmp_path, body)
    out = tmp_path / "run"
    rc = hsv_main(["run", "--scenario", scenario, "--mode", mode, "--duration", "2", "--out", str(out),
                   "--no-plots", *extra])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert named in err, err
    assert not out.exists() and not (tmp_path / "logs").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == (["case.toml"] if body is not None else [])


def test_a_bad_option_syntax_for_a_process_is_refused_before_anything_starts(tmp_path, capsys):
    out = tmp_path / "run"
    rc = hsv_main(["run", "--scenario", "fig2", "--mode", "realtime", "--out", str(out), "--fcs-arg=--phase-us=abc"])
    err = capsys.readouterr().err
    assert rc == 2 and "--phase-us" in err and "invalid float value" in err
    assert not out.exists()


@pytest.fixture
def keep_signal_handlers():
    """The processes' main() installs SIGINT/SIGTERM handlers: restore pytest's afterwards."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in saved.items():
        signal.signal(s, h)


@pytest.mark.parametrize("side, argv, named", [
    ("fcs", ["--sensor-timeout-ms", "nan"], "--sensor-timeout-ms"),
    ("fcs", ["--phase-us", "nan"], "--phase-us"),
    ("fcs", ["--spin-margin-us", "-1"], "--spin-margin-us"),
    ("fcs", ["--telemetry-rate", "7"], "--telemetry-rate"),
    ("plant", ["--failsafe-timeout-ms", "nan"], "--failsafe-timeout-ms"),
    ("plant", ["--failsafe-grace-ms", "-1"], "--failsafe-grace-ms"),
    ("plant", ["--telemetry-rate", "7"], "--telemetry-rate"),
])
def test_the_processes_refuse_the_same_options_on_their_own(tmp_path, capsys, keep_signal_handlers, side, argv, named):
    from fcs.app.main import main as fcs_main
    from fcs.icd.key_file import generate_key_file
    from sim_bridge.app.main import main as plant_main
    from sim_bridge.plant.scenario import scenario_path
    key = generate_key_file(tmp_path / "k.key")
    run_dir = tmp_path / "run"
    common = ["--scenario", str(scenario_path("fig2")), "--key-file", str(key), "--run-dir", str(run_dir),
              "--mode", "realtime"]
    rc = (fcs_main if side == "fcs" else plant_main)([*common, *argv])
    err = capsys.readouterr().err
    assert rc == 2 and named in err, err
    assert not run_dir.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.key"]  # no replay state either
