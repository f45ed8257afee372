"""Every `hsv` sub-command given a non-empty `--out`: exit 2 with one line naming the problem, nothing
written, no traceback (or, where --out is an export folder, the export beside what is there).

In process through `sim_bridge.tools.cli.main.main` (what the `hsv` script runs), plus the issue's own
case as the real command line. A sub-command added to `hsv` without a case here fails the first test.
"""
import os
import subprocess
import sys

import pytest

from sim_bridge.tools.cli.main import COMMANDS, main


@pytest.fixture
def full(tmp_path):
    d = tmp_path / "full"
    d.mkdir(mode=0o700)
    (d / "someone.txt").write_text("already here\n")
    return d


# sub-command -> its arguments before --out, and what a non-empty --out is for it
CASES = {
    "run": (["--scenario", "fig2"], "run folder"),
    "bench": ([], "run folder"),
    "timing": ([], "run folder"),
    "compare-observers": ([], "run folder"),
    "campaign": (["box-fig6"], "run folder"),
    "screenshot": (["RUN"], "png"),
    "tlog": (["RUN"], "export folder"),
    "scenarios": ([], "no --out"),
    "keygen": (["KEY"], "no --out"),
    "dialect": (["path"], "no --out"),
    "kernels": ([], "no --out"),
    "collect": (["RUN"], "no --out"),
}


def _hsv(argv, capsys) -> tuple[int, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:       # argparse: exit 2 after its usage line and one error line
        rc = exc.code
    err = capsys.readouterr().err
    return rc, err


def test_every_sub_command_has_a_case():
    assert set(CASES) == set(COMMANDS)


@pytest.mark.parametrize("command", sorted(c for c, (_, kind) in CASES.items() if kind != "export folder"))
def test_a_non_empty_out_is_refused_in_one_line_and_nothing_is_written(command, full, tmp_path, capsys):
    """(hsv tlog's --out is an export folder that may hold other files: test_tlog_cmd.py, on a real run.)"""
    args, kind = CASES[command]
    args = [str(tmp_path / "KEY") if a == "KEY" else str(tmp_path) if a == "RUN" else a for a in args]
    (tmp_path / "run.rrd").write_bytes(b"a recording (never read: --out is refused first)")
    before = sorted(os.listdir(full))
    rc, err = _hsv([command, *args, "--out", str(full)], capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert "Traceback" not in err
    errors = [ln for ln in lines if "error:" in ln]
    assert len(errors) == 1, err
    if kind == "run folder":
        assert lines == errors and "is not empty" in errors[0] and str(full) in errors[0]
    elif kind == "png":
        assert "is a folder" in errors[0]
    else:
        assert "unrecognized arguments: --out" in errors[0]
    assert sorted(os.listdir(full)) == before
    assert not (tmp_path / "KEY").exists()


def test_a_screenshot_into_a_folder_is_refused_before_any_rendering(tmp_path, full, capsys):
    rrd = tmp_path / "run.rrd"
    rrd.write_bytes(b"not read: the --out check comes first")
    rc, err = _hsv(["screenshot", str(rrd), "--out", str(full)], capsys)
    assert rc == 2 and err.count("\n") == 1 and "is a folder" in err


@pytest.mark.process
def test_hsv_bench_out_on_a_non_empty_folder_is_one_line_exit_2(full):
    """The issue's case, as typed: `hsv bench --out DIR` printed a RunDirError traceback."""
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "bench", "--out", str(full)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("hsv bench: error: --out ") and "not empty" in r.stderr
