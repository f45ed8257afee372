"""`hsv collect` refuses what is not this run's, in one line, writing nothing (no processes; the whole
flow, the board's files brought back and the run folder finished, is in test_two_machines.py)."""
import argparse
import json
import os

import pytest

from sim_bridge.tools.cli import collect_cmd


def _run(tmp_path, name="run", key_plant="aa", key_fcs="aa"):
    run = tmp_path / name
    run.mkdir(mode=0o750)
    (run / "run.json").write_text(json.dumps({"mode": "lockstep", "telemetry": "off", "telemetry_rate": 100}))
    (run / "plant_summary.json").write_text(json.dumps({"key_id": key_plant}))
    return run


def _collect(run, source=None):
    return collect_cmd.main(argparse.Namespace(run_dir=str(run), source=str(source) if source else None))


def test_a_folder_that_is_not_a_run_of_hsv_run_is_refused(tmp_path, capsys):
    (tmp_path / "x").mkdir()
    assert _collect(tmp_path / "x") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a run folder of `hsv run`" in err[0]


def test_a_run_without_the_flight_computers_files_says_how_to_bring_them(tmp_path, capsys):
    assert _collect(_run(tmp_path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scp -p" in err[0] and "--from DIR" in err[0]


def test_files_of_another_run_are_refused_by_their_key_id(tmp_path, capsys):
    run = _run(tmp_path, key_plant="1111222233334444")
    board = tmp_path / "board"
    board.mkdir()
    (board / "fcs_summary.json").write_text(json.dumps({"key_id": "9999888877776666", "exit_reason": "done"}))
    (board / "fcs_history.npz").write_bytes(b"PK")
    (board / "link.key").write_bytes(bytes(32))          # never copied: only the flight computer's outputs
    assert _collect(run, board) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "of another run" in err[0] and "9999888877776666" in err[0]
    assert sorted(p.name for p in run.iterdir()) == ["plant_summary.json", "run.json"]     # nothing copied


def test_a_symbolic_link_among_the_boards_files_is_refused_and_not_followed(tmp_path, capsys):
    run = _run(tmp_path)
    board = tmp_path / "board"
    board.mkdir()
    secret = tmp_path / "secret.txt"
    secret.write_text("not the flight computer's")
    (board / "fcs_summary.json").write_text(json.dumps({"key_id": "aa", "exit_reason": "done"}))
    (board / "fcs_history.npz").write_bytes(b"PK")
    os.symlink(secret, board / "fcs.log")
    assert _collect(run, board) == 2
    err = capsys.readouterr().err.strip()
    assert "symbolic link" in err and not (run / "fcs.log").exists()


@pytest.mark.parametrize("name, private", [("fcs_checkpoint.bin", True), ("fcs_perf.npz", False)])
def test_copied_files_get_their_modes(tmp_path, name, private):
    board = tmp_path / "board"
    board.mkdir()
    (board / name).write_bytes(b"x" * 10)
    run = _run(tmp_path)
    assert collect_cmd.copy_fcs_files(board, run) == [name]
    assert (run / name).read_bytes() == b"x" * 10
    assert (os.stat(run / name).st_mode & 0o777) == (0o600 if private else 0o640)
