"""Start, query and stop the fault proxy as a child process (``python -m sim_bridge.tools.faults``).

Usage::

    with FaultProxyProcess("loss=0.05,seed=3", plant_port=14560, work_dir=run_dir) as proxy:
        fcs_target_port = proxy.listen_port      # point the fcs here instead of at the plant
        ...
    final_stats = proxy.final_stats               # dict written by the proxy at exit
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from fcs.runtime.process.child import ChildProcess
from sim_bridge.tools.faults.status_files import read_json


class FaultProxyError(RuntimeError):
    """The proxy process failed to start, or exited with an error."""


class FaultProxyProcess:
    """Handle on one fault-proxy child process; its files live in ``work_dir``."""

    def __init__(
        self,
        spec_text: str,
        plant_port: int,
        *,
        work_dir: str | os.PathLike,
        listen_port: int = 0,
        listen_host: str = "127.0.0.1",
        plant_side_port: int = 0,
        fcs_port: int | None = None,
        stats_interval_s: float = 1.0,
        origin: str | int = "first",
        extra_args: tuple[str, ...] = (),
        name: str = "fault_proxy",
    ) -> None:
        self.spec_text = spec_text
        self.work_dir = Path(work_dir)
        self.ready_path = self.work_dir / f"{name}.ready.json"
        self.stats_path = self.work_dir / f"{name}.stats.json"
        self.stderr_path = self.work_dir / f"{name}.stderr.txt"
        self.command = [
            sys.executable, "-m", "sim_bridge.tools.faults", "--spec", spec_text,
            "--listen-host", listen_host, "--listen-port", str(listen_port), "--plant-port", str(plant_port),
            "--plant-side-port", str(plant_side_port),
            *(("--fcs-port", str(fcs_port)) if fcs_port is not None else ()),
            "--stats-out", str(self.stats_path), "--stats-interval-s", repr(float(stats_interval_s)),
            "--ready-file", str(self.ready_path), "--origin", str(origin), *extra_args,
        ]
        self.ready: dict | None = None
        self.final_stats: dict | None = None
        self.returncode: int | None = None
        self.name = name
        self._child: ChildProcess | None = None

    @property
    def pid(self) -> int | None:
        return self._child.pid if self._child else None

    @property
    def listen_port(self) -> int:
        """Port the fcs must send to (available after ``start``)."""
        if self.ready is None:
            raise FaultProxyError("proxy not started")
        return int(self.ready["listen_port"])

    @property
    def plant_side_port(self) -> int:
        """Source port the plant sees (available after ``start``)."""
        if self.ready is None:
            raise FaultProxyError("proxy not started")
        return int(self.ready["plant_side_port"])

    def _stderr_text(self) -> str:
        try:
            return self.stderr_path.read_text(encoding="utf-8", errors="replace").strip()
        except FileNotFoundError:
            return ""

    def start(self, timeout_s: float = 15.0) -> dict:
        """Launch the process and wait for its ready file; return the ready JSON."""
        if self._child is not None:
            raise FaultProxyError("proxy already started")
        self.work_dir.mkdir(parents=True, exist_ok=True)
        for path in (self.ready_path, self.stats_path):
            path.unlink(missing_ok=True)
        with open(self.stderr_path, "wb") as stderr_file:
            child = self._child = ChildProcess(self.name, self.command, env=dict(os.environ),
                                               stdout=subprocess.DEVNULL, stderr=stderr_file)
        ready = child.wait_ready_file(self.ready_path, timeout_s, accept=lambda r: r.get("pid") == child.pid)
        if ready is not None:
            self.ready = ready
            return ready
        code = child.poll()
        if code is not None:
            self.returncode = code
            raise FaultProxyError(f"fault proxy exited with code {code} during start-up: {self._stderr_text()}")
        self.kill()
        raise FaultProxyError(f"fault proxy not ready after {timeout_s} s: {self._stderr_text()}")

    def read_stats(self) -> dict | None:
        """Latest stats JSON written by the running proxy (None before the first write)."""
        return read_json(self.stats_path)

    def stop(self, timeout_s: float = 10.0, signum: int = signal.SIGTERM) -> dict:
        """Signal the proxy (SIGTERM or SIGINT), wait, and return its final stats; raise unless exit 0."""
        if self._child is None:
            raise FaultProxyError("proxy not started")
        self.returncode = self._child.stop(timeout_s, signum)
        if self._child.killed:
            raise FaultProxyError(f"fault proxy ignored {signal.Signals(signum).name} for {timeout_s} s; killed")
        if self.returncode != 0:
            raise FaultProxyError(f"fault proxy exited with code {self.returncode}: {self._stderr_text()}")
        stats = read_json(self.stats_path)
        if stats is None or not stats.get("final"):
            raise FaultProxyError("fault proxy exited without writing final stats")
        self.final_stats = stats
        return stats

    def kill(self) -> None:
        """SIGKILL the process if it is still running (no stats are written)."""
        if self._child is not None:
            self.returncode = self._child.kill()

    def __enter__(self) -> "FaultProxyProcess":
        self.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._child is None or self._child.poll() is not None:
            return
        if exc_type is None:
            self.stop()
        else:
            try:
                self.stop()
            except FaultProxyError:
                pass
