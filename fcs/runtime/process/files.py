"""Files a process writes, each atomically (temp file + rename): a killed process never leaves half a file."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np


def write_json_atomic(path: str | os.PathLike, data) -> None:
    """`data` as indented JSON (numpy scalars and arrays converted) at `path`."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=2, default=_json_default)
        fh.write("\n")
    os.replace(tmp, path)


def save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """Arrays into an .npz at `path`."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def load_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)
