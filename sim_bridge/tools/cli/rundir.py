"""Run folders under logs/ (or --out), created fresh, and atomic JSON writing.

A run folder is created by this run, mode 0750, and holds nothing it did not write: an existing
`--out` is accepted only if it is an empty directory (not a symbolic link) owned by the user and
not writable by group or others; anything else is refused (RunDirError: `hsv run` exits 2, having
written nothing), so nobody can plant a key, a symlink or a tlog into a run.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

from fcs.runtime.process.files import UnsafeFileError, check_folder, write_json_atomic

RUN_DIR_MODE = 0o750


class RunDirError(ValueError):
    """The run folder cannot be used; the message says why."""


def logs_root() -> Path:
    """logs/ in the current directory, or $HSV_LOGS_DIR."""
    return Path(os.environ.get("HSV_LOGS_DIR", "logs"))


def check_out_dir(out: str) -> None:
    """RunDirError unless `out` does not exist yet or is an empty directory that is safely ours
    (fcs.runtime.process.files.check_folder). Creates nothing (called before any input of a run is
    acted on)."""
    p = Path(out)
    try:
        exists = check_folder(p, f"--out {p}")
    except UnsafeFileError as exc:
        raise RunDirError(str(exc)) from None
    if exists and any(True for _ in os.scandir(p)):
        raise RunDirError(f"--out {p} is not empty: a run folder is created fresh (choose a new folder, "
                          f"or remove this one)")


def new_run_dir(label: str, out: str | None = None) -> Path:
    """`out` if given (checked by check_out_dir, created with mode 0750), else a new
    logs/<YYYYmmdd-HHMMSS>-<label>[-n]/ (mode 0750)."""
    if out:
        check_out_dir(out)
        p = Path(out)
        p.parent.mkdir(parents=True, exist_ok=True)
        try:
            p.mkdir(mode=RUN_DIR_MODE)
        except FileExistsError:
            check_out_dir(out)  # the empty folder accepted above, or one made meanwhile: checked again
        os.chmod(p, RUN_DIR_MODE)
        return p
    root = logs_root()
    root.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for n in range(1000):
        p = root / (f"{stamp}-{label}" + (f"-{n}" if n else ""))
        try:
            p.mkdir(mode=RUN_DIR_MODE)
        except FileExistsError:
            continue
        os.chmod(p, RUN_DIR_MODE)
        return p
    raise RuntimeError(f"cannot create a run folder under {root}")


def write_json(path: str | Path, data) -> None:
    """Write JSON atomically (temp file + rename), so a killed process never leaves half a file."""
    write_json_atomic(path, data)
