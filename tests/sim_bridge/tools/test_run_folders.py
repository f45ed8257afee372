"""Safe files (issue 14): a run folder is created fresh and holds nothing it did not write.

`hsv run --out DIR` refuses a folder that is not empty (a planted key or symlink), owned by another
user, writable by others, or a symbolic link: exit 2 with a clear message, nothing written (the
planted files untouched). Key files are never written through or into what is there, and are
loaded only from a regular file of the user's (not a FIFO, a symlink or a device). These tests run
as root in CI, which can os.chown to another uid and os.mkfifo.
"""
from __future__ import annotations

import os
import stat
import time

import pytest

from fcs.icd.key_file import KeyFileError, generate_key_file, load_key_file
from fcs.runtime.process.files import UnsafeFileError, open_for_writing, read_private, write_atomic
from sim_bridge.tools.cli.main import main as hsv_main
from sim_bridge.tools.cli.rundir import new_run_dir

OTHER_UID = 4242


def _hsv_run(out, capsys, mode="realtime") -> tuple[int, str]:
    rc = hsv_main(["run", "--scenario", "fig2", "--mode", mode, "--duration", "2", "--out", str(out), "--no-plots"])
    return rc, capsys.readouterr().err


def test_a_planted_key_in_the_out_folder_is_refused_and_left_alone(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir(mode=0o700)
    planted = out / "link.key"
    planted.write_bytes(b"\x07" * 32)
    os.chown(planted, OTHER_UID, OTHER_UID)  # another user planted it, to read the run's key
    rc, err = _hsv_run(out, capsys)
    assert rc == 2 and "not empty" in err and "nothing was started or written" in err
    assert sorted(p.name for p in out.iterdir()) == ["link.key"]
    assert planted.read_bytes() == b"\x07" * 32 and planted.stat().st_uid == OTHER_UID


def test_a_planted_symlink_in_the_out_folder_is_refused_and_its_target_untouched(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir(mode=0o700)
    target = tmp_path / "precious"
    target.write_bytes(b"do not overwrite")
    (out / "link.key").symlink_to(target)
    rc, err = _hsv_run(out, capsys, mode="lockstep")
    assert rc == 2 and "not empty" in err
    assert target.read_bytes() == b"do not overwrite"


@pytest.mark.parametrize("problem", ["other owner", "group writable", "symlink", "a file"])
def test_an_unsafe_out_folder_is_refused_with_exit_2(tmp_path, capsys, problem):
    out = tmp_path / "run"
    if problem == "symlink":
        real = tmp_path / "real"
        real.mkdir(mode=0o700)
        out.symlink_to(real)
        expected = "symbolic link"
    elif problem == "a file":
        out.write_text("")
        expected = "not a folder"
    else:
        out.mkdir(mode=0o700)
        if problem == "other owner":
            os.chown(out, OTHER_UID, OTHER_UID)
            expected = f"owned by uid {OTHER_UID}"
        else:
            os.chmod(out, 0o770)
            expected = "writable by group or others"
    rc, err = _hsv_run(out, capsys)
    assert rc == 2 and expected in err, err
    if out.is_dir() and not out.is_symlink():
        assert not any(out.iterdir())


def test_a_new_run_folder_is_0750_and_an_empty_own_folder_is_accepted(tmp_path):
    p = new_run_dir("x", str(tmp_path / "a" / "b"))
    assert stat.S_IMODE(p.stat().st_mode) == 0o750
    empty = tmp_path / "empty"
    empty.mkdir(mode=0o755)
    assert stat.S_IMODE(new_run_dir("x", str(empty)).stat().st_mode) == 0o750


def test_the_key_is_created_exclusively_0600_and_never_through_a_symlink(tmp_path):
    target = tmp_path / "target"
    target.write_bytes(b"keep")
    link = tmp_path / "link.key"
    link.symlink_to(target)
    with pytest.raises(KeyFileError, match="already exists"):
        generate_key_file(link)
    assert target.read_bytes() == b"keep"
    generate_key_file(link, overwrite=True)  # replaces the name with a new file; the target is untouched
    assert not link.is_symlink() and stat.S_IMODE(link.stat().st_mode) == 0o600 and target.read_bytes() == b"keep"
    foreign = tmp_path / "foreign.key"
    foreign.write_bytes(b"\x01" * 32)
    os.chown(foreign, OTHER_UID, OTHER_UID)
    generate_key_file(foreign, overwrite=True)  # a new inode of ours, the old one is not written
    assert foreign.stat().st_uid == os.geteuid() and stat.S_IMODE(foreign.stat().st_mode) == 0o600


def test_a_fifo_key_is_refused_at_once_instead_of_blocking(tmp_path):
    fifo = tmp_path / "link.key"
    os.mkfifo(fifo, 0o600)
    t0 = time.monotonic()
    with pytest.raises(KeyFileError, match="not a regular file .a FIFO"):
        load_key_file(fifo)
    assert time.monotonic() - t0 < 5.0  # bound only: without O_NONBLOCK open() would block for ever


@pytest.mark.parametrize("kind", ["symlink", "other owner", "device"])
def test_a_key_that_is_a_symlink_another_users_or_a_device_is_refused(tmp_path, kind):
    path = tmp_path / "link.key"
    if kind == "symlink":
        real = generate_key_file(tmp_path / "real.key")
        path.symlink_to(real)
        expected = "symbolic link"
    elif kind == "other owner":
        generate_key_file(path)
        os.chown(path, OTHER_UID, OTHER_UID)
        expected = f"owned by uid {OTHER_UID}"
    else:
        path = "/dev/zero"
        expected = "character device"
    with pytest.raises(KeyFileError, match=expected):
        load_key_file(path)


def test_the_processes_refuse_an_unsafe_key_with_exit_2_and_write_nothing(tmp_path, capsys):
    import signal

    from fcs.app.main import main as fcs_main
    from sim_bridge.app.main import main as plant_main
    from sim_bridge.plant.scenario import scenario_path
    fifo = tmp_path / "fifo.key"
    os.mkfifo(fifo, 0o600)
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for main in (fcs_main, plant_main):
            run_dir = tmp_path / "run"
            rc = main(["--scenario", str(scenario_path("fig2")), "--key-file", str(fifo), "--run-dir", str(run_dir)])
            assert rc == 2 and "FIFO" in capsys.readouterr().err
            assert not run_dir.exists()
    finally:
        for s, h in saved.items():
            signal.signal(s, h)


def test_private_files_are_written_0600_never_through_a_symlink_nor_into_another_users_file(tmp_path):
    target = tmp_path / "target"
    target.write_text("keep")
    (tmp_path / "out.tlog").symlink_to(target)
    with pytest.raises(UnsafeFileError, match="symbolic link"):
        open_for_writing(tmp_path / "out.tlog")
    foreign = tmp_path / "foreign.bin"
    foreign.write_text("theirs")
    os.chown(foreign, OTHER_UID, OTHER_UID)
    with pytest.raises(UnsafeFileError, match="owned by uid"):
        open_for_writing(foreign)
    assert foreign.read_text() == "theirs" and target.read_text() == "keep"  # neither truncated
    write_atomic(tmp_path / "state.json", b"{}", 0o600)
    assert stat.S_IMODE((tmp_path / "state.json").stat().st_mode) == 0o600
    assert read_private(tmp_path / "state.json", 10, "state") == b"{}"


PRIVATE = {"link.key", "traffic.tlog", "fcs_checkpoint.bin"}  # and the replay state beside the key


def _modes(run) -> dict[str, int]:
    return {p.name: stat.S_IMODE(p.lstat().st_mode) for p in run.rglob("*")}


@pytest.mark.process
def test_a_runs_files_are_not_world_readable_and_the_key_tlog_checkpoint_and_replay_state_are_0600(tmp_path):
    """The issue found traffic.tlog 0644: a sniffer's capture for replays. Every file of a run (.rrd
    telemetry included) is 0640 at most, the private ones 0600, the folder 0750."""
    from hsv_harness import hsv
    run = tmp_path / "run"
    hsv("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "1.5", "--out", str(run), "--no-plots",
        "--telemetry", "on", timeout=300)
    modes = _modes(run)
    print({k: oct(v) for k, v in sorted(modes.items())})
    assert stat.S_IMODE(run.stat().st_mode) == 0o750
    assert PRIVATE <= set(modes) and any(n.endswith(".rrd") for n in modes)
    replay = [n for n in modes if n.startswith("link.key.replay-")]
    assert len(replay) == 2  # one per process identity
    for name, mode in modes.items():
        assert mode & 0o027 == 0, (name, oct(mode))
        if name in PRIVATE or name in replay:
            assert mode == 0o600, (name, oct(mode))
