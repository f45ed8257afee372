"""Child processes of `hsv`: started with their output in the run folder, stopped cleanly."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path


class ChildProcess:
    """A child whose stdout and stderr go to `log_path`; `stop()` is SIGTERM, then SIGKILL."""

    def __init__(self, name: str, argv: list[str], log_path: Path, env: dict | None = None) -> None:
        self.name = name
        self.argv = argv
        self.log_path = log_path
        self._log = open(log_path, "ab", buffering=0)
        e = dict(os.environ)
        e["PYTHONUNBUFFERED"] = "1"
        e.update(env or {})
        self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT, env=e,
                                     stdin=subprocess.DEVNULL)
        self.returncode: int | None = None

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self) -> int | None:
        self.returncode = self.proc.poll()
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)

    def stop(self, term_timeout_s: float = 10.0) -> int:
        """SIGTERM (the child flushes and exits 0), then SIGKILL after term_timeout_s."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(term_timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self.returncode = self.proc.returncode
        self._log.close()
        return self.returncode


def wait_ready_file(path: Path, child: ChildProcess, timeout_s: float, stop=lambda: False) -> dict | None:
    """The JSON a child writes once it listens; None if it exits, stop() says so, or time runs out."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if stop() or child.poll() is not None:
            return None
        if path.exists():
            try:
                return json.loads(path.read_text())
            except (OSError, ValueError):
                pass  # being written: the writer renames atomically, so this is rare
        time.sleep(0.02)
    return None
