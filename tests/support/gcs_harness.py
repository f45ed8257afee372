"""Helpers of the ground-station tests: free ports, a listening 'ground station', real-time runs."""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from hsv_harness import RT_SCHED, hsv_background

BIN = Path(sys.executable).parent
RUN_ARGS = ("--scenario", "fig2", "--mode", "realtime", "--no-plots", "--telemetry", "off", *RT_SCHED)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def env_with_home(home: Path) -> dict:
    """The environment of a user whose home is `home` (pymavlink reads ~/.pymavlink there)."""
    home.mkdir(parents=True, exist_ok=True)
    return {**os.environ, "HOME": str(home), "MAVLINK20": "1"}


def install_dialect(env: dict) -> subprocess.CompletedProcess:
    """The documented step, `hsv dialect install`, for the user of `env`."""
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "dialect", "install"], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r


def realtime_run(out: Path, duration_s: float, *extra: str) -> subprocess.Popen:
    return hsv_background("run", *RUN_ARGS, "--duration", str(duration_s), "--out", str(out), *extra)


def finish(p: subprocess.Popen, timeout_s: float = 120.0) -> tuple[dict, dict]:
    """Wait for an `hsv run`; (metrics.json, plant_summary.json) of its folder."""
    out, err = p.communicate(timeout=timeout_s)
    assert p.returncode == 0, err[-3000:]
    run_dir = Path(next(line.split()[-1] for line in out.splitlines() if "run folder" in line))
    return (json.loads((run_dir / "metrics.json").read_text()),
            json.loads((run_dir / "plant_summary.json").read_text()))


class GroundStation:
    """A UDP socket at 127.0.0.1:port that keeps reading (as a ground station would) and learns the
    vehicle's address from the first datagram."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.1)
        self.vehicle: tuple | None = None
        self.seen = threading.Event()
        self.frames: list[bytes] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, src = self.sock.recvfrom(65536)
            except (socket.timeout, OSError):
                continue
            self.frames.append(data)
            if self.vehicle is None:
                self.vehicle = src
                self.seen.set()

    def send(self, data: bytes) -> None:
        self.sock.sendto(data, self.vehicle)

    def close(self) -> None:
        self._stop.set()
        self._t.join(2.0)
        self.sock.close()


class LineReader:
    """Collects a child's output lines in a thread; wait_for(pattern) waits on the lines, not a sleep."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.lines: list[str] = []
        self._cv = threading.Condition()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        for line in self.proc.stdout:
            with self._cv:
                self.lines.append(line.rstrip("\n"))
                self._cv.notify_all()

    def wait_for(self, predicate, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        with self._cv:
            while not predicate(self.lines):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(min(left, 0.2))
        return True
