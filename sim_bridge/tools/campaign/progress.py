"""The live progress of a campaign: one terminal line and progress.json.

  box-fig6  120/400 done (pass 110, fail 10, error 0)  running 2  lost 0  1.93 runs/s  ETA 2m25s

On a terminal the line is redrawn in place (at most 4 times a second); otherwise (a log file, CI) a
line is printed every `log_every_s`. progress.json (atomic) holds the same counters for scripts and
tests: done, passed, failed, errors, running, lost, total, runs_per_s, eta_s, finished.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from sim_bridge.tools.cli.rundir import write_json


def _duration(s: float | None) -> str:
    if s is None:
        return "-"
    s = int(round(s))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class Progress:
    def __init__(self, name: str, total: int, already_done: int, path: Path | None, stream=None,
                 log_every_s: float = 10.0) -> None:
        self.name = name
        self.total = total
        self.done = already_done
        self.session_done = 0
        self.passed = self.failed = self.errors = self.lost = 0
        self.running = 0
        self.path = path
        self.stream = stream or sys.stdout
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.log_every_s = log_every_s
        self.t0 = time.monotonic()
        self._last_print = 0.0
        self._last_json = 0.0
        self.finished = False

    def start(self) -> None:
        """The clock of runs/s and ETA starts here (after the cluster is up)."""
        self.t0 = time.monotonic()

    def count(self, passed: bool | None, error: bool) -> None:
        self.done += 1
        self.session_done += 1
        if error:
            self.errors += 1
        elif passed:
            self.passed += 1
        else:
            self.failed += 1

    def rate(self) -> float | None:
        dt = time.monotonic() - self.t0
        return self.session_done / dt if self.session_done and dt > 0 else None

    def snapshot(self) -> dict:
        r = self.rate()
        left = self.total - self.done
        return {"name": self.name, "done": self.done, "total": self.total, "passed": self.passed,
                "failed": self.failed, "errors": self.errors, "running": self.running, "lost": self.lost,
                "runs_per_s": round(r, 4) if r else None, "eta_s": round(left / r, 1) if r else None,
                "elapsed_s": round(time.monotonic() - self.t0, 2), "finished": self.finished}

    def line(self) -> str:
        s = self.snapshot()
        rate = f"{s['runs_per_s']:.2f} runs/s" if s["runs_per_s"] else "- runs/s"
        return (f"{self.name}  {s['done']}/{s['total']} done (pass {s['passed']}, fail {s['failed']}, "
                f"error {s['errors']})  running {s['running']}  lost {s['lost']}  {rate}  "
                f"ETA {_duration(s['eta_s'])}")

    def update(self, force: bool = False) -> None:
        now = time.monotonic()
        if self.path is not None and (force or now - self._last_json >= 0.5):
            self._last_json = now
            write_json(self.path, self.snapshot())
        if self.tty:
            if force or now - self._last_print >= 0.25:
                self._last_print = now
                self.stream.write("\r\033[K" + self.line())
                self.stream.flush()
        elif force or now - self._last_print >= self.log_every_s:
            self._last_print = now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        self.finished = True
        self.update(force=True)
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
