"""Atomic JSON status files (ready file, stats file) for the fault-proxy process."""

from __future__ import annotations

import json
import os

from fcs.runtime.process import files


def write_json_atomic(path: str | os.PathLike, payload: dict) -> None:
    """``payload`` as JSON (sorted keys) at ``path``, through the one atomic writer: readers never see
    a partial file, they see the old content or the new one."""
    files.write_json_atomic(path, payload, sort_keys=True)


def read_json(path: str | os.PathLike) -> dict | None:
    """Parsed JSON object at ``path``, or None if the file does not exist yet."""
    try:
        with open(path, encoding="utf-8") as handle:
            return json.load(handle)
    except FileNotFoundError:
        return None
