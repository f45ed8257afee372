"""Warm restart: the flight computer's adaptive state, checkpointed atomically at 1 Hz.

What is saved (fcs.law.flight_computer.FlightComputer.state): the command filters, the PI integrator,
the DSC's four networks and its filter states, the estimator's state (observer estimates and
networks, or the UKF's mean and covariance), the last commands, plus the step and the mission it
belongs to. The 1 Hz task captures it (a few kB, off the 1 kHz path) and hands it to a writer
thread, which writes `fcs_checkpoint.bin` through a temp file and an atomic rename: a killed
process leaves the previous or the new checkpoint, never half of one.

`fcs --resume` loads it, restores the flight computer and takes over from the live plant: the DSC
filters re-initialise from the first sample (no kick), the observer is re-seeded from the measurements.
"""
from __future__ import annotations

import json
import os
import threading
from pathlib import Path

import numpy as np

from fcs.runtime.process.files import PRIVATE_MODE, UnsafeFileError, read_private, write_atomic

FORMAT_VERSION = 1
MAX_CHECKPOINT_BYTES = 64 << 20


class CheckpointError(ValueError):
    """A checkpoint that cannot be used (missing, corrupt, or of another mission)."""


MAGIC = b"HSVCKPT1"


def _flatten(d: dict, prefix: str, out: dict) -> None:
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            _flatten(v, key + "/", out)
        else:
            out[key] = np.asarray(v, dtype=np.float64)


def _unflatten(flat: dict) -> dict:
    root: dict = {}
    for key, v in flat.items():
        parts = key.split("/")
        node = root
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = v if v.ndim else float(v)
    return root


def encode_checkpoint(state: dict, meta: dict) -> bytes:
    """MAGIC, a JSON header (meta, names, shapes), then the float64 values: a few us to build,
    so the writer thread holds the GIL only briefly (a zip/npz writer held it for milliseconds
    and made the 1 kHz loop slip once per second)."""
    flat: dict = {}
    _flatten(state, "", flat)
    header = {"format_version": FORMAT_VERSION, "meta": meta,
              "arrays": [[k, list(v.shape)] for k, v in flat.items()]}
    hb = json.dumps(header).encode()
    data = b"".join(v.tobytes() for v in flat.values())
    return MAGIC + len(hb).to_bytes(4, "little") + hb + data


def decode_checkpoint(blob: bytes) -> tuple[dict, dict]:
    if blob[:8] != MAGIC:
        raise CheckpointError("not a checkpoint file (bad magic)")
    n = int.from_bytes(blob[8:12], "little")
    header = json.loads(blob[12:12 + n])
    if header.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"unknown checkpoint format {header.get('format_version')!r}")
    flat, off = {}, 12 + n
    for name, shape in header["arrays"]:
        count = int(np.prod(shape)) if shape else 1
        end = off + 8 * count
        if end > len(blob):
            raise CheckpointError("checkpoint file is truncated")
        flat[name] = np.frombuffer(blob[off:end], dtype=np.float64).reshape(shape).copy()
        off = end
    meta = dict(header["meta"])
    meta["format_version"] = header["format_version"]
    return _unflatten(flat), meta


def write_checkpoint(path: str | os.PathLike, state: dict, meta: dict) -> None:
    """state: nested dict of floats and arrays; meta: mission, estimator, step (JSON values).
    Temp file (mode 0600, never through a symlink), fsync, atomic rename: a reader sees the old or the
    new checkpoint, never half."""
    write_atomic(path, encode_checkpoint(state, meta), PRIVATE_MODE, fsync=True)


def read_checkpoint(path: str | os.PathLike) -> tuple[dict, dict]:
    """(state, meta) of a checkpoint file; CheckpointError if it cannot be read or trusted (read like
    the key: a regular file owned by the user, mode 0600, fcs.runtime.process.files.read_private)."""
    try:
        blob = read_private(path, MAX_CHECKPOINT_BYTES, "checkpoint")
    except FileNotFoundError:
        raise CheckpointError(f"cannot read checkpoint {path}: it does not exist") from None
    except UnsafeFileError as exc:
        raise CheckpointError(str(exc)) from None
    try:
        return decode_checkpoint(blob)
    except (ValueError, KeyError, TypeError) as exc:
        raise CheckpointError(f"checkpoint {path} is corrupt: {exc}") from exc


class CheckpointWriter:
    """Writes handed-over states in a background thread (latest wins); `capture` never blocks."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self._pending: tuple[dict, dict] | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = False
        self.written = 0
        self.errors = 0
        self.last_error = ""
        self.last_step = -1
        self._thread = threading.Thread(target=self._run, name="checkpoint-writer", daemon=True)
        self._thread.start()

    def capture(self, state: dict, meta: dict) -> None:
        with self._lock:
            self._pending = (state, meta)
        self._wake.set()

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            with self._lock:
                item, self._pending = self._pending, None
            if item is not None:
                try:
                    write_checkpoint(self.path, *item)
                    self.written += 1
                    self.last_step = int(item[1].get("step", -1))
                except (OSError, UnsafeFileError) as exc:
                    self.errors += 1
                    self.last_error = str(exc)
            if self._stop:
                return

    def close(self) -> None:
        self._stop = True
        self._wake.set()
        self._thread.join(5.0)

    def summary(self) -> dict:
        return {"path": str(self.path), "written": self.written, "errors": self.errors,
                "last_step": self.last_step, "last_error": self.last_error}
