"""The one atomic writer (fcs.runtime.process.files): what each entry point writes, with which mode, and
that a failure leaves the old file whole and no temp file behind. Fast, no processes."""
from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

from fcs.runtime.process.files import (PRIVATE_MODE, SHARED_MODE, UnsafeFileError, atomic_file, atomic_path,
                                       check_folder, create_new, load_npz, save_npz, write_atomic,
                                       write_json_atomic)


def _mode(p) -> int:
    return stat.S_IMODE(os.lstat(p).st_mode)


def _leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".tmp" in p.name)


def test_write_atomic_takes_bytes_or_text_and_sets_the_mode_exactly(tmp_path):
    old = os.umask(0o077)  # a stricter umask than the mode asked for: the mode still wins
    try:
        write_atomic(tmp_path / "a.bin", b"\x00\xff", PRIVATE_MODE, fsync=True)
        write_atomic(tmp_path / "b.txt", "line one\nälpha\n")
    finally:
        os.umask(old)
    assert (tmp_path / "a.bin").read_bytes() == b"\x00\xff" and _mode(tmp_path / "a.bin") == 0o600
    assert (tmp_path / "b.txt").read_text(encoding="utf-8") == "line one\nälpha\n"
    assert _mode(tmp_path / "b.txt") == SHARED_MODE and _leftovers(tmp_path) == []


def test_a_writer_that_fails_leaves_the_old_file_whole_and_no_temp_file(tmp_path):
    target = tmp_path / "report.md"
    write_atomic(target, "old\n")
    with pytest.raises(RuntimeError, match="mid-write"):
        with atomic_file(target) as fh:
            fh.write(b"half of the new")
            raise RuntimeError("killed mid-write")
    assert target.read_text() == "old\n" and _leftovers(tmp_path) == []


def test_the_rename_replaces_a_symlink_name_and_never_writes_through_it(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("keep")
    (tmp_path / "status.json").symlink_to(victim)
    write_json_atomic(tmp_path / "status.json", {"b": 1, "a": np.float64(2.5)}, sort_keys=True)
    assert victim.read_text() == "keep" and not (tmp_path / "status.json").is_symlink()
    text = (tmp_path / "status.json").read_text()
    assert json.loads(text) == {"a": 2.5, "b": 1} and text.index('"a"') < text.index('"b"')


def test_npz_round_trips(tmp_path):
    save_npz(tmp_path / "h.npz", {"x": np.arange(5), "y": np.ones((2, 3))})
    back = load_npz(tmp_path / "h.npz")
    assert np.array_equal(back["x"], np.arange(5)) and back["y"].shape == (2, 3)
    assert _mode(tmp_path / "h.npz") == SHARED_MODE and _leftovers(tmp_path) == []


def test_atomic_path_publishes_what_a_tool_wrote_with_the_mode_and_the_suffix_kept(tmp_path):
    with atomic_path(tmp_path / "run.rrd", PRIVATE_MODE) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".rrd" and tmp.name.startswith(".")
        tmp.write_bytes(b"RRF2")
    assert (tmp_path / "run.rrd").read_bytes() == b"RRF2" and _mode(tmp_path / "run.rrd") == 0o600


def test_atomic_path_refuses_a_tool_that_wrote_nothing_or_left_a_link(tmp_path):
    with pytest.raises(UnsafeFileError, match="temp file"):
        with atomic_path(tmp_path / "out.rrd"):
            pass
    victim = tmp_path / "victim"
    victim.write_text("keep")
    with pytest.raises(UnsafeFileError, match="temp file"):
        with atomic_path(tmp_path / "out.rrd") as tmp:
            tmp.symlink_to(victim)
    assert not (tmp_path / "out.rrd").exists() and victim.read_text() == "keep"
    assert _leftovers(tmp_path) == []


def test_create_new_never_replaces_anything(tmp_path):
    create_new(tmp_path / "link.key", b"k" * 32, PRIVATE_MODE, fsync=True)
    assert _mode(tmp_path / "link.key") == 0o600
    with pytest.raises(FileExistsError):
        create_new(tmp_path / "link.key", b"other")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    with pytest.raises(FileExistsError):
        create_new(tmp_path / "dangling", b"x")
    assert (tmp_path / "link.key").read_bytes() == b"k" * 32 and not (tmp_path / "nowhere").exists()


def test_check_folder_accepts_only_a_real_folder_of_ours_that_others_cannot_write(tmp_path):
    assert check_folder(tmp_path / "missing", "out") is False
    ours = tmp_path / "ours"
    ours.mkdir(mode=0o750)
    os.chmod(ours, 0o750)
    assert check_folder(ours, "out") is True
    (tmp_path / "link").symlink_to(ours)
    with pytest.raises(UnsafeFileError, match="symbolic link"):
        check_folder(tmp_path / "link", "out")
    (tmp_path / "file").write_text("x")
    with pytest.raises(UnsafeFileError, match="not a folder"):
        check_folder(tmp_path / "file", "out")
    os.chmod(ours, 0o770)
    with pytest.raises(UnsafeFileError, match="writable by group or others"):
        check_folder(ours, "out")
    os.chmod(ours, 0o750)
    os.chown(ours, 65534, 65534)
    with pytest.raises(UnsafeFileError, match="owned by uid 65534"):
        check_folder(ours, "out")


def test_a_missing_folder_is_an_oserror_as_open_gives_it(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_json_atomic(tmp_path / "no" / "status.json", {})
    assert not (tmp_path / "no").exists()
