"""Process plumbing shared by the `fcs` and `sim-bridge` processes (off the hot path).

- `StopFlag`: SIGINT / SIGTERM set a flag the loops poll; a second signal exits at once.
- `Log`: one line per event to stdout, prefixed with the process name and its uptime; the
  orchestrator redirects stdout into the run folder (`fcs.log`, `plant.log`).
- `write_json_atomic`: temp file + rename, so a killed process never leaves half a file.
"""
from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED = 0, 1, 2, 3


class StopFlag:
    """Set by SIGINT/SIGTERM (a requested stop: the process flushes its logs and exits 0)."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal_name = ""

    def install(self) -> "StopFlag":
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)
        return self

    def _handler(self, signum, _frame) -> None:
        if self.event.is_set():  # a second signal: the user insists
            os._exit(130)
        self.signal_name = signal.Signals(signum).name
        self.event.set()

    def is_set(self) -> bool:
        return self.event.is_set()


class Log:
    def __init__(self, name: str, stream=None) -> None:
        self.name = name
        self.stream = stream or sys.stdout
        self.t0 = time.monotonic()

    def __call__(self, msg: str) -> None:
        self.stream.write(f"[{self.name} {time.monotonic() - self.t0:9.3f}s] {msg}\n")
        self.stream.flush()


def write_json_atomic(path: str | os.PathLike, data) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=2, default=_json_default)
        fh.write("\n")
    os.replace(tmp, path)


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)
