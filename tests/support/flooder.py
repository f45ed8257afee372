"""A bounded junk flood at one UDP port on 127.0.0.1, from a process of its own (the attacker's CPU is
not the test's). `python flooder.py PORT RATE_HZ COUNT MAX_S OUT_JSON` sends COUNT datagrams (random
junk, 16-80 bytes, never a MAVLink magic) at RATE_HZ (0: as fast as it can), for at most MAX_S seconds,
then writes {"sent", "send_errors", "elapsed_s", "source"} to OUT_JSON (atomically). `Flooder` starts
it from a test and reads the result; the test sees the source address in the receivers' per-source
counts. Pacing: bursts of at most 100 datagrams, each as soon as the rate allows.
"""
from __future__ import annotations

import json
import os
import random
import socket
import subprocess
import sys
import time
from pathlib import Path


def flood(port: int, rate_hz: float, count: int, max_s: float, out: str) -> None:
    rng = random.Random(port)
    pool = [bytes([rng.randrange(0, 0xFD)]) + rng.randbytes(rng.randrange(15, 80)) for _ in range(1024)]
    dest = ("127.0.0.1", port)
    sent = errors = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        src = s.getsockname()
        Path(out + ".started.tmp").write_text(json.dumps({"source": f"{src[0]}:{src[1]}"}))
        os.replace(out + ".started.tmp", out + ".started")  # atomically: the test reads it once it exists
        t0 = time.perf_counter()
        end = t0 + max_s
        send = s.sendto
        while sent < count:
            now = time.perf_counter()
            if now >= end:
                break
            burst = min(100, count - sent)
            if rate_hz > 0:
                due = int((now - t0) * rate_hz) - sent
                if due <= 0:
                    time.sleep(0.0002)
                    continue
                burst = min(burst, due)
            for i in range(burst):
                try:
                    send(pool[(sent + i) & 1023], dest)
                except OSError:  # e.g. ENOBUFS: not sent, counted
                    errors += 1
            sent += burst
        elapsed = time.perf_counter() - t0
    result = {"sent": sent - errors, "send_errors": errors, "elapsed_s": elapsed, "source": f"{src[0]}:{src[1]}"}
    tmp = out + ".tmp"
    Path(tmp).write_text(json.dumps(result))
    os.replace(tmp, out)


class Flooder:
    """The flood process; `wait()` returns its result (sent = datagrams that left the socket)."""

    def __init__(self, port: int, rate_hz: float, count: int, max_s: float, work_dir: Path, name: str = "flood") -> None:
        self.out = work_dir / f"{name}.json"
        self.proc = subprocess.Popen([sys.executable, __file__, str(port), str(rate_hz), str(count), str(max_s),
                                      str(self.out)])
        deadline = time.monotonic() + 30.0
        started = Path(str(self.out) + ".started")
        while not started.exists():
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise AssertionError("the flood process did not start")
            time.sleep(0.01)
        self.source = json.loads(started.read_text())["source"]  # written atomically by the flood process

    def wait(self, timeout_s: float) -> dict:
        self.proc.wait(timeout_s)
        return json.loads(self.out.read_text())

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


if __name__ == "__main__":
    flood(int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), sys.argv[5])
