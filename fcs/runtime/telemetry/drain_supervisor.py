"""Parent side of the drain process: spawn it, hand over the config, hear its status, end it.

`DrainSupervisor.start(config_frame)` runs `python -m fcs.runtime.telemetry.drain_process` (a fresh
interpreter, started as every child is: fcs.runtime.process.child.ChildProcess), writes the framed config to its stdin and waits (bounded) for "ready". A daemon
thread then blocks on the status pipe (no GIL held while it waits, so it costs the control
thread nothing) and wakes only when the drain reports a problem or exits. A drain that dies
mid-run is reported once through `report`; the recorder's rings simply fill and drop.
"""
from __future__ import annotations

import os
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from fcs.runtime.process.child import ChildProcess
from fcs.runtime.telemetry.drain_protocol import parse_status_line
from fcs.runtime.telemetry.sink import TelemetrySinkError

DRAIN_MODULE = "fcs.runtime.telemetry.drain_process"
PYTHON_EXECUTABLE = sys.executable   # the drain runs under the same interpreter (and venv)
KILL_WAIT_S = 2.0


@dataclass
class ReadyInfo:
    """What the drain process opened (its "ready" message)."""

    enabled: bool
    sinks: list[str] = field(default_factory=list)
    serve_uri: str | None = None
    viewer_pid: int | None = None
    problems: list[str] = field(default_factory=list)
    scheduling: str = ""


def _child_env() -> dict[str, str]:
    """The parent's environment, with this checkout's `fcs` importable first and no BLAS
    thread pools (the drain needs none)."""
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(
        os.pathsep) if p])
    return env


def pinned_cpus() -> set[int]:
    """CPUs the calling thread is restricted to, if it is pinned (else an empty set).

    The drain process inherits the affinity of the thread that starts it (usually the control
    loop): it is told to stay off these CPUs when others exist.
    """
    try:
        mine = os.sched_getaffinity(0)
    except (OSError, AttributeError):
        return set()
    return set(mine) if mine != set(range(os.cpu_count() or 1)) else set()


class DrainSupervisor:
    """One drain process (see module docstring). `report(message)` records a problem."""

    def __init__(self, report: Callable[[str], None]) -> None:
        self._report = report
        self._child: ChildProcess | None = None
        self._proc: subprocess.Popen | None = None   # the child's Popen: its status and config pipes
        self._reader: threading.Thread | None = None
        self._answered = threading.Event()   # ready, fatal or exit seen
        self._ready: ReadyInfo | None = None
        self._fatal: dict | None = None
        self._stopping = False
        self._exit_expected = False
        self.final_seen = False
        self.returncode: int | None = None

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None else None

    @property
    def alive(self) -> bool:
        return self._proc is not None and self.returncode is None and self._proc.poll() is None

    def start(self, config_frame: bytes, timeout_s: float, nice_increment: int = 0
              ) -> ReadyInfo | None:
        """Spawn and hand over; ReadyInfo, or None if it could not start (reported).

        Raises TelemetrySinkError (e.g. the .rrd cannot be created) or ValueError (bad
        configuration) when the drain process refuses its configuration.
        """
        # -P: no current directory on sys.path, so the `fcs` imported is the one of PYTHONPATH
        argv = [PYTHON_EXECUTABLE, "-P", "-m", DRAIN_MODULE, "--nice", str(int(nice_increment)),
                "--avoid-cpus", ",".join(str(c) for c in sorted(pinned_cpus()))]
        try:
            self._child = ChildProcess("telemetry drain", argv, env=_child_env(), stdin=subprocess.PIPE,
                                       stdout=subprocess.PIPE, stderr=None)
            self._proc = self._child.proc
        except OSError as exc:
            self._report(f"telemetry drain process could not start ({exc}); telemetry is not "
                         "recorded (pushes are dropped and counted)")
            return None
        self._reader = threading.Thread(target=self._read_status, name="telemetry-status",
                                        daemon=True)
        self._reader.start()
        # Written from a helper thread: a frame larger than the pipe buffer must not block
        # start() beyond timeout_s if the drain never reads it.
        threading.Thread(target=self._write_config, args=(config_frame,),
                         name="telemetry-config", daemon=True).start()
        if not self._answered.wait(timeout_s):
            self._report(f"telemetry drain process (pid {self._proc.pid}) not ready within "
                         f"{timeout_s:.0f} s; killed it, telemetry is not recorded")
            self._exit_expected = True
            self.kill()
            self.request_stop()
            return None
        if self._ready is None:   # it exits (or exited): once it is gone, close our end
            self._exit_expected = True
            self.wait(KILL_WAIT_S) or self.kill()
            self.request_stop()
        if self._fatal is not None:
            category, message = self._fatal.get("category"), str(self._fatal.get("message"))
            if category == "sink":
                raise TelemetrySinkError(message)
            if category == "config":
                raise ValueError(message)
            self._report(f"{message}; telemetry is not recorded")
            return None
        if self._ready is None:
            self._report(f"telemetry drain process exited at start-up (exit code "
                         f"{self.returncode}); telemetry is not recorded (pushes are dropped "
                         "and counted)")
            return None
        return self._ready

    def request_stop(self) -> None:
        """Close the drain's stdin (it then finishes; set the stop flag in shm first)."""
        self._stopping = True
        if self._proc is not None and self._proc.stdin is not None:
            try:
                self._proc.stdin.close()
            except OSError:
                pass

    def wait(self, timeout_s: float) -> bool:
        """True once the drain process has exited and its status is read (bounded wait)."""
        if self._reader is None:
            return True
        self._reader.join(timeout_s)
        return not self._reader.is_alive()

    def kill(self) -> None:
        """SIGKILL the drain process (only ours, by pid) and reap it."""
        if self._child is None or self._child.poll() is not None:
            return
        self._stopping = True
        self._child.kill(KILL_WAIT_S)
        self.wait(KILL_WAIT_S)

    # ---- helper threads ------------------------------------------------------------------

    def _write_config(self, frame: bytes) -> None:
        try:
            self._proc.stdin.write(frame)
            self._proc.stdin.flush()
        except (OSError, ValueError):
            pass  # it died (or was stopped) already: the reader sees the end of its output

    def _read_status(self) -> None:
        proc = self._proc
        try:
            for line in proc.stdout:   # blocks in read(): no GIL held while idle
                msg = parse_status_line(line)
                if msg is not None:
                    self._on_message(msg)
        except (OSError, ValueError):
            pass
        self.returncode = proc.wait()
        try:
            proc.stdout.close()   # stdin stays for request_stop(): the writer owns it
        except OSError:
            pass
        answered = self._answered.is_set()
        self._answered.set()
        if not answered or self._exit_expected:
            return
        if not self._stopping:
            self._report(f"telemetry drain process (pid {proc.pid}) died (exit code "
                         f"{self.returncode}); from now on rows and events are not recorded "
                         "(pushes go on and are dropped and counted)")
        elif self.returncode != 0 or not self.final_seen:
            self._report(f"telemetry drain process (pid {proc.pid}) ended with exit code "
                         f"{self.returncode} while finishing; the recording may lack its end")

    def _on_message(self, msg: dict) -> None:
        kind = msg["kind"]
        if kind == "ready" and self._ready is None:
            self._ready = ReadyInfo(
                enabled=bool(msg.get("enabled")), sinks=[str(s) for s in msg.get("sinks", [])],
                serve_uri=msg.get("serve_uri"), viewer_pid=msg.get("viewer_pid"),
                problems=[str(p) for p in msg.get("problems", [])],
                scheduling=str(msg.get("scheduling", "")))
            self._exit_expected = not self._ready.enabled   # nothing to record: it exits
            self._answered.set()
        elif kind == "fatal":
            if not self._answered.is_set():
                self._fatal = msg
                self._exit_expected = True
                self._answered.set()
            else:
                self._report(str(msg.get("message")))
        elif kind == "problem":
            self._report(str(msg.get("message")))
        elif kind == "final":
            self.final_seen = True
