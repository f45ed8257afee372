"""One way to run a child process: start it, wait for it to be ready, stop it with a bounded
terminate-then-kill, collect its exit code.

Used by every parent in the project: `hsv run`'s process pair and standby (sim_bridge/tools/cli/),
the fault-proxy launcher (sim_bridge/tools/faults/process_launcher.py) and the telemetry drain
supervisor (fcs/runtime/telemetry/drain_supervisor.py). A child is a fresh interpreter (fork+exec by
subprocess, never a bare fork of a process holding sockets and threads), with stdin closed unless
asked, its output in a log file or where the caller says, and every wait bounded. Only the child it
started is ever signalled, by its own Popen handle. Off the hot path.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

READY_POLL_S = 0.02   # ready-file polling period while starting (not a hot path)
KILL_WAIT_S = 5.0     # how long a SIGKILLed child is given to be reaped


class ChildProcess:
    """A started child process (started by the constructor; OSError if it cannot be).

    `log_path`: stdout and stderr appended to that file (closed when the child is reaped); else
    `stdout`/`stderr` as for subprocess.Popen. `env`: the child's whole environment; else the
    parent's with PYTHONUNBUFFERED=1 and `extra_env`. `returncode` is None while it runs, then its
    exit code (negative: the signal that ended it); `killed` says whether stop() had to SIGKILL it.
    """

    def __init__(self, name: str, argv: list[str], log_path: Path | None = None, *,
                 env: dict[str, str] | None = None, extra_env: dict[str, str] | None = None,
                 stdin=subprocess.DEVNULL, stdout=None, stderr=None) -> None:
        self.name = name
        self.argv = list(argv)
        self.log_path = log_path
        self.returncode: int | None = None
        self.killed = False
        self._log = open(log_path, "ab", buffering=0) if log_path is not None else None
        if env is None:
            env = {**os.environ, "PYTHONUNBUFFERED": "1", **(extra_env or {})}
        try:
            self.proc = subprocess.Popen(
                self.argv, stdin=stdin, env=env, close_fds=True,
                stdout=self._log if self._log is not None else stdout,
                stderr=subprocess.STDOUT if self._log is not None else stderr)
        except BaseException:
            self._close_log()
            raise

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self) -> int | None:
        """The exit code if the child has exited (reaped), else None."""
        return self._collect(self.proc.poll())

    def wait(self, timeout_s: float) -> int | None:
        """The exit code once the child exits within timeout_s, else None (it still runs)."""
        try:
            return self._collect(self.proc.wait(timeout_s))
        except subprocess.TimeoutExpired:
            return None

    def send_signal(self, signum: int) -> None:
        """`signum` to the child, if it still runs."""
        if self.proc.poll() is None:
            self.proc.send_signal(signum)

    def stop(self, term_timeout_s: float = 10.0, signum: int = signal.SIGTERM,
             kill_wait_s: float = KILL_WAIT_S) -> int | None:
        """`signum` (SIGTERM: the child flushes and exits), then SIGKILL if it has not exited within
        term_timeout_s (`killed` is then True); the exit code, None only if even SIGKILL did not
        end it within kill_wait_s (a child stuck in the kernel)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signum)
            if self.wait(term_timeout_s) is None:
                self.kill(kill_wait_s)
        return self.poll()

    def kill(self, wait_s: float = KILL_WAIT_S) -> int | None:
        """SIGKILL the child if it still runs and reap it (bounded); its exit code."""
        if self.proc.poll() is None:
            self.killed = True
            try:
                self.proc.kill()
            except OSError:
                pass  # it exited meanwhile
            return self.wait(wait_s)
        return self.poll()

    def wait_ready_file(self, path: Path, timeout_s: float, stop: Callable[[], bool] = lambda: False,
                        accept: Callable[[dict], bool] = lambda ready: True) -> dict | None:
        """The JSON object the child writes to `path` (atomically) once it is ready and that
        `accept` takes; None if the child exits first, `stop()` says so or timeout_s passes (the
        caller tells which by poll())."""
        deadline = time.monotonic() + timeout_s
        while True:
            if stop():
                return None
            ready = _read_json(path)
            if ready is not None and accept(ready):
                return ready
            if self.poll() is not None or time.monotonic() >= deadline:
                return None
            time.sleep(READY_POLL_S)

    def __enter__(self) -> "ChildProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _collect(self, code: int | None) -> int | None:
        if code is not None:
            self.returncode = code
            self._close_log()
        return code

    def _close_log(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None


def _read_json(path: Path) -> dict | None:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None  # not there yet (or, rarely, a non-atomic writer mid-write): asked again
    return data if isinstance(data, dict) else None
