"""What the control process and its drain process tell each other (besides shared memory).

parent -> drain, in argv: `--nice N --avoid-cpus a,b` (scheduling, applied before any import
    that starts threads; see `fcs.runtime.telemetry.drain_process`);
parent -> drain, on the drain's stdin: one `DrainConfig`, framed as an 8-byte big-endian
    length + pickle. The pipe then stays open and silent: its end-of-file tells the drain that
    the parent closed it (close()) or died (SIGKILL included).
drain -> parent, on the drain's original stdout (the drain points its fd 1 at stderr, so a
    stray print cannot corrupt the channel): JSON lines, each {"kind": ...}:
    ready   {enabled, sinks, serve_uri, viewer_pid, problems, pid, scheduling} - streaming;
    fatal   {category: "sink" | "config" | "internal", message}   - could not start;
    problem {message}                                              - reported once each;
    final   {unlinked}                                             - everything sent, exiting.
Counters travel through the shared-memory header instead (`fcs.runtime.telemetry.shm_segment`).
"""
from __future__ import annotations

import json
import os
import pickle
import struct
from dataclasses import dataclass

from fcs.runtime.telemetry.events import EventTable
from fcs.runtime.telemetry.schema import TelemetrySchema
from fcs.runtime.telemetry.shm_segment import SegmentLayout
from fcs.runtime.telemetry.sink import SinkConfig

STDIN_FD = 0                 # the drain reads its config, then end-of-file, here
MAX_CONFIG_BYTES = 64 << 20
MAX_PROBLEMS = 64            # distinct problems a drain process reports, then one "suppressed"
MAX_PROBLEM_CHARS = 1000
_LEN = struct.Struct(">Q")


class ProtocolError(RuntimeError):
    """A malformed configuration frame."""


@dataclass
class DrainConfig:
    """Everything the drain process needs; sent pickled (all fields must pickle).

    blueprint: True = build the dashboard from `schema` in the drain; False = none; or a
        ready `rerun.blueprint.Blueprint`. Periods and timeouts in seconds.
    shm_name, layout, parent_pid: the block of this run and its creator, filled in by
        `TelemetryRecorder.start()` (the recorder keeps the rest from its construction).
    """

    application_id: str
    recording_id: str
    recording_name: str | None
    schema: TelemetrySchema
    sinks: SinkConfig
    blueprint: object
    event_table: EventTable
    drain_period_s: float
    flush_period_s: float
    flush_timeout_s: float
    shm_name: str = ""
    layout: SegmentLayout | None = None
    parent_pid: int = 0


def encode_config(cfg: DrainConfig) -> bytes:
    """Frame a config; ValueError (saying what to change) if part of it cannot be pickled."""
    try:
        payload = pickle.dumps(cfg, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:
        raise ValueError(f"telemetry configuration cannot be sent to the drain process ({exc}); "
                         "event formats must be str templates or module-level functions, "
                         "and a blueprint must be a rerun.blueprint.Blueprint") from exc
    return _LEN.pack(len(payload)) + payload


def _read_exact(fd: int, n: int) -> bytes:
    parts, got = [], 0
    while got < n:
        chunk = os.read(fd, min(n - got, 1 << 20))
        if not chunk:
            raise ProtocolError(f"stdin closed after {got} of {n} bytes")
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def read_config(fd: int) -> DrainConfig:
    """Read one framed config from fd (unbuffered, so nothing after it is consumed)."""
    (n,) = _LEN.unpack(_read_exact(fd, _LEN.size))
    if not 0 < n <= MAX_CONFIG_BYTES:
        raise ProtocolError(f"config frame of {n} bytes (limit {MAX_CONFIG_BYTES})")
    cfg = pickle.loads(_read_exact(fd, n))
    if not isinstance(cfg, DrainConfig):
        raise ProtocolError(f"config frame holds {type(cfg).__name__}, expected DrainConfig")
    return cfg


def parse_status_line(line: bytes) -> dict | None:
    """One status message, or None if the line is not one (ignored by the parent)."""
    try:
        msg = json.loads(line)
    except (ValueError, UnicodeDecodeError):
        return None
    return msg if isinstance(msg, dict) and isinstance(msg.get("kind"), str) else None


class StatusWriter:
    """Drain side of the status channel: never raises, reports each problem once."""

    def __init__(self, fd: int) -> None:
        self._fd = fd
        self._seen: set[str] = set()
        self.broken = False   # the parent is gone (EPIPE): keep draining, stop writing

    def send(self, kind: str, **fields) -> None:
        if self.broken:
            return
        data = (json.dumps({"kind": kind, **fields}) + "\n").encode()
        try:
            while data:
                data = data[os.write(self._fd, data):]
        except OSError:
            self.broken = True

    def problem(self, message: str) -> None:
        """Report `message` once (bounded in count and length, so the pipe never fills)."""
        message = message[:MAX_PROBLEM_CHARS]
        if message in self._seen:
            return
        if len(self._seen) == MAX_PROBLEMS:
            message = f"more than {MAX_PROBLEMS} telemetry problems; further ones suppressed"
        if len(self._seen) > MAX_PROBLEMS:
            return
        self._seen.add(message)
        self.send("problem", message=message)
