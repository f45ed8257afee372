"""docs/two-machines.md's commands are real (no processes): each is accepted by the parser and the checks
of the program it names, exactly as written. The namespace tests (test_two_machines.py) run them."""
import shlex

import pytest

from fcs.app.options import parse_options as parse_fcs
from sim_bridge.app.options import parse_options as parse_plant
from sim_bridge.tools.cli import run_cmd
from sim_bridge.tools.cli.main import build_parser
from two_machines import docs_blocks

BLOCKS = docs_blocks()


def test_the_page_has_every_block_the_tests_run():
    assert set(BLOCKS) >= {"ws-run", "copy-to-board", "board", "collect", "lossy-run", "viewer", "viewer-run",
                           "rt-run", "by-hand"}


@pytest.mark.parametrize("name", ["ws-run", "lossy-run", "rt-run", "viewer-run"])
def test_the_workstations_hsv_run_lines_are_accepted_before_anything_starts(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)     # the run folder the line names must not exist yet: a fresh place
    line, = BLOCKS[name]
    argv = shlex.split(line)
    assert argv[:2] == [".venv/bin/hsv", "run"] and "--remote-fcs" in argv and "--bind" in argv
    args = build_parser().parse_args(argv[1:])
    sc = run_cmd.load_checked(args)
    assert sc is not None and run_cmd.refusal(sc, args) is None


def test_the_boards_line_is_the_flight_computers_and_is_accepted():
    line, = BLOCKS["board"]
    argv = shlex.split(line.replace("RECORDING_ID", "3c9f7a52-3b9e-4d2a-9a3e-1f0b6f1d2c4e"))
    assert argv[0] == ".venv/bin/fcs"
    opts = parse_fcs(argv[1:], here=False)
    assert opts.plant == "10.200.0.1:14600" and opts.key_file == "logs/hil-fig6/link.key"


def test_the_copy_lines_use_ssh_and_scp_only_and_keep_the_keys_mode():
    (to_board,), (back,) = BLOCKS["copy-to-board"], BLOCKS["collect"]
    parts = [shlex.split(p) for p in to_board.split("&&")] + [shlex.split(back.split("&&")[0])]
    assert [p[0] for p in parts] == ["ssh", "scp", "scp"] and all("-p" in p for p in parts[1:])
    assert shlex.split(back.split("&&")[1])[:2] == [".venv/bin/hsv", "collect"]


def test_the_by_hand_lines_are_accepted_by_each_program():
    keygen, plant, fcs = BLOCKS["by-hand"]
    assert shlex.split(keygen)[:2] == [".venv/bin/hsv", "keygen"]
    p = parse_plant(shlex.split(plant)[1:])
    f = parse_fcs(shlex.split(fcs)[1:], here=False)
    assert p.bind == "10.200.0.1:14600" == f.plant and p.key_file == f.key_file


def test_the_viewer_lines_opt_out_of_its_usage_reports_and_listen_on_the_bench_address():
    opt_out, viewer = BLOCKS["viewer"]
    assert shlex.split(opt_out) == ["rerun", "analytics", "disable"]
    assert shlex.split(viewer) == ["rerun", "--bind", "10.200.0.1", "--port", "9876"]
