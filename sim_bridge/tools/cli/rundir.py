"""Run folders under logs/ and atomic JSON writing."""
from __future__ import annotations

import os
import time
from pathlib import Path

from fcs.runtime.process.files import write_json_atomic


def logs_root() -> Path:
    """logs/ in the current directory, or $HSV_LOGS_DIR."""
    return Path(os.environ.get("HSV_LOGS_DIR", "logs"))


def new_run_dir(label: str, out: str | None = None) -> Path:
    """`out` if given (created), else logs/<YYYYmmdd-HHMMSS>-<label>[-n]/."""
    if out:
        p = Path(out)
        p.mkdir(parents=True, exist_ok=True)
        return p
    root = logs_root()
    root.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for n in range(1000):
        p = root / (f"{stamp}-{label}" + (f"-{n}" if n else ""))
        try:
            p.mkdir()
            return p
        except FileExistsError:
            continue
    raise RuntimeError(f"cannot create a run folder under {root}")


def write_json(path: str | Path, data) -> None:
    """Write JSON atomically (temp file + rename), so a killed process never leaves half a file."""
    write_json_atomic(path, data)
