"""Warm restart: the flight computer's adaptive state, checkpointed atomically at 1 Hz.

What is saved (fcs.flight_computer.FlightComputer.state): the command filters, the PI integrator,
the DSC's four networks and its filter states, the estimator's state (observer estimates and
networks, or the UKF's mean and covariance), the last commands, plus the step and the mission it
belongs to. The 1 Hz task captures it (a few kB, off the 1 kHz path) and hands it to a writer
thread, which writes `fcs_checkpoint.npz` through a temp file and an atomic rename: a killed
process leaves the previous or the new checkpoint, never half of one.

`fcs --resume` loads it, restores the flight computer and takes over from the live plant: the DSC
filters re-initialise from the first sample (no kick), the observer is re-seeded from the measurements.
"""
from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np

FORMAT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that cannot be used (missing, corrupt, or of another mission)."""


def _flatten(d: dict, prefix: str, out: dict) -> None:
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            _flatten(v, key + "/", out)
        else:
            out[key] = np.asarray(v, dtype=float)


def _unflatten(flat: dict) -> dict:
    root: dict = {}
    for key, v in flat.items():
        parts = key.split("/")
        node = root
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = v if v.ndim else float(v)
    return root


def write_checkpoint(path: str | os.PathLike, state: dict, meta: dict) -> None:
    """state: nested dict of floats and arrays; meta: mission, estimator, step (strings/ints)."""
    flat: dict = {}
    _flatten(state, "state/", flat)
    for k, v in meta.items():
        flat[f"meta/{k}"] = np.asarray(v)
    flat["meta/format_version"] = np.asarray(FORMAT_VERSION)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    with open(tmp, "wb") as fh:
        np.savez(fh, **flat)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_checkpoint(path: str | os.PathLike) -> tuple[dict, dict]:
    """(state, meta) of a checkpoint file; CheckpointError if it cannot be read."""
    try:
        with np.load(path, allow_pickle=False) as z:
            flat = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise CheckpointError(f"cannot read checkpoint {path}: {exc}") from exc
    meta = {k[5:]: (v.item() if v.ndim == 0 else v) for k, v in flat.items() if k.startswith("meta/")}
    if meta.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {path}: unknown format {meta.get('format_version')!r}")
    state = _unflatten({k[6:]: v for k, v in flat.items() if k.startswith("state/")})
    return state, meta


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
                except OSError as exc:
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
