"""Replay protection that survives a restart with the same key (MAVLink 2 signing spec).

The spec asks a receiver to keep, per stream (sysid, compid, link_id), the newest signing timestamp
it accepted, and a sender never to reuse one, also across restarts. Each signing identity of a
process (the fcs: system 1 component 1; the plant: system 2 component 1) keeps that state in a file
beside the key file, `<key file>.replay-<sysid>-<compid>.json` (mode 0600, JSON):
    own_timestamp_10us   the newest timestamp this identity signed (or observed from its peer)
    streams              {link_id: newest timestamp accepted from the peer on that link}
    saved_wall_10us      when it was written
The 1 Hz task hands a snapshot to a writer thread (`ReplayKeeper.capture`: temp file + rename, no
fsync; a killed process leaves the previous or the new file); `close()` writes the last one with
fsync at exit.

At start-up (`load_replay_state`, before anything is created) the file is read like the key (a regular
file owned by the user, not readable by others; a planted or broken one refuses the start). The
keeper then presets the receiver's stream table and the signing clock, and sets the receiver's
floor (FrameVerifier.floor_10us):
    floor = max(newest timestamp in the file, this process's signing clock at start)
so a frame signed at or before the floor is refused (REPLAY) on every stream, known or new. Both
processes sign with the host's wall clock: every frame of an earlier run was signed before this
process started, so it is refused, whether captured 1 s or a day ago; the file covers a wall clock
set back between runs. A peer that keeps running across our restart (the plant, when the fcs is
restarted with --resume) signs after our start: accepted. Signing timestamps never enter a history,
so none of this can change a lockstep run.
"""
from __future__ import annotations

import json
import os
import threading
from dataclasses import dataclass, field
from pathlib import Path

from fcs.runtime.process.files import PRIVATE_MODE, UnsafeFileError, read_private, write_atomic

MAX_STATE_BYTES = 64 * 1024
FORMAT = "hsv-replay-state-1"


class ReplayStateError(ValueError):
    """The replay state file cannot be trusted or read (the message names it)."""


def replay_state_path(key_path: str | os.PathLike, system_id: int, component_id: int) -> Path:
    """Where the signing identity (system_id, component_id) keeps its replay state for this key."""
    p = Path(key_path)
    return p.with_name(f"{p.name}.replay-{int(system_id)}-{int(component_id)}.json")


@dataclass
class ReplayState:
    """What a previous process of this identity knew (empty: the key's first use by it)."""

    path: Path
    own_timestamp_10us: int = 0
    streams: dict[int, int] = field(default_factory=dict)
    found: bool = False

    @property
    def newest_10us(self) -> int:
        return max([self.own_timestamp_10us, *self.streams.values()])


def load_replay_state(key_path: str | os.PathLike, system_id: int, component_id: int) -> ReplayState:
    """The identity's replay state beside `key_path`; ReplayStateError if the file is unsafe or corrupt."""
    path = replay_state_path(key_path, system_id, component_id)
    try:
        raw = read_private(path, MAX_STATE_BYTES, "replay state file")
    except FileNotFoundError:
        return ReplayState(path)
    except UnsafeFileError as exc:
        raise ReplayStateError(str(exc)) from None
    try:
        d = json.loads(raw)
        if d.get("format") != FORMAT:
            raise ValueError(f"format is {d.get('format')!r}, not {FORMAT!r}")
        own = int(d["own_timestamp_10us"])
        streams = {int(k): int(v) for k, v in d["streams"].items()}
        if own < 0 or any(not 0 <= k <= 255 or v < 0 for k, v in streams.items()):
            raise ValueError("negative timestamp or link id outside 0..255")
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ReplayStateError(f"replay state file {path} is corrupt ({exc}); remove it to start afresh "
                               f"(frames signed before the new process starts are refused anyway)") from None
    return ReplayState(path, own, streams, True)


class ReplayKeeper:
    """Applies a loaded ReplayState to one receiver (FrameVerifier) and its SigningClock, and keeps
    the file up to date: `capture()` at 1 Hz (never blocks), `close()` at exit."""

    def __init__(self, state: ReplayState, verifier, clock) -> None:
        self.path = state.path
        self.verifier = verifier
        self.clock = clock
        self.loaded = state.found
        clock.observe(state.own_timestamp_10us)
        verifier.preset_streams(state.streams)
        self.floor_10us = max(state.newest_10us, clock.now_10us())
        verifier.floor_10us = self.floor_10us
        self.saves = self.errors = 0
        self.last_error = ""
        self._pending: bytes | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="replay-state-writer", daemon=True)
        self._thread.start()

    def _snapshot(self) -> bytes:
        return json.dumps({"format": FORMAT, "own_timestamp_10us": self.clock.timestamp_10us,
                           "streams": {str(k): v for k, v in self.verifier.stream_timestamps().items()},
                           "saved_wall_10us": self.clock.wall_10us()}).encode()

    def capture(self) -> None:
        """Hand the present state to the writer thread (1 Hz, off the 1 kHz path)."""
        with self._lock:
            self._pending = self._snapshot()
        self._wake.set()

    def _write(self, blob: bytes, fsync: bool) -> None:
        try:
            write_atomic(self.path, blob, PRIVATE_MODE, fsync=fsync)
            self.saves += 1
        except (OSError, UnsafeFileError) as exc:
            self.errors += 1
            self.last_error = str(exc)

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            with self._lock:
                blob, self._pending = self._pending, None
            if self._stop:
                return
            if blob is not None:
                self._write(blob, fsync=False)

    def close(self) -> None:
        """Stop the writer and write the final state (with fsync); idempotent."""
        if self._stop:
            return
        self._stop = True
        self._wake.set()
        self._thread.join(5.0)
        self._write(self._snapshot(), fsync=True)

    def summary(self) -> dict:
        return {"path": str(self.path), "loaded": self.loaded, "floor_10us": self.floor_10us, "saves": self.saves,
                "errors": self.errors, "last_error": self.last_error}
