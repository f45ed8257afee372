"""Process plumbing shared by the `fcs` and `sim-bridge` processes (off the hot path).

- `StopFlag`: SIGINT / SIGTERM set a flag the loops poll; a second signal exits at once.
- `Log`: one line per event to stdout, prefixed with the process name and its uptime; the
  orchestrator redirects stdout into the run folder (`fcs.log`, `plant.log`).
- the exit codes of both processes and of `hsv` (one definition).
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time

# Exit codes: 0 done (or stopped by SIGINT/SIGTERM), 1 link or process failure, 2 bad input, 3 diverged.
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
