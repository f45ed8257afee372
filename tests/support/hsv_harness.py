"""Test helpers: run `hsv` as a real command (its own processes, real UDP on 127.0.0.1)."""
from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

# The loops under SCHED_FIFO, sleeping to 50 us before each tick instead of spinning (docs/standby.md): under
# SCHED_OTHER another process on the two cores starves a healthy lane for up to 48 ms, and spinning FIFO loops
# (the plant, two lanes, the fault proxy) can exceed the kernel's RT budget of a core (95 %), which stops all
# of them on that core for the rest of the second. (The defaults of the real-time scheduling work.)
RT_SCHED = ("--fcs-arg=--rt-priority", "--fcs-arg=--spin-margin-us=50", "--fcs-arg=--standby-spin-margin-us=50",
            "--plant-arg=--rt-priority", "--plant-arg=--spin-margin-us=50")


def hsv(*args: str, timeout: float = 300.0, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", *args], capture_output=True,
                       text=True, timeout=timeout)
    print(r.stdout[-3000:])
    print(r.stderr[-2000:], file=sys.stderr)
    if check and r.returncode != 0:
        raise AssertionError(f"hsv {' '.join(args)} exited {r.returncode}: {r.stderr[-2000:]}")
    return r


def hsv_background(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sim_bridge.tools.cli.main", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_file(path: Path, timeout_s: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists():
            try:
                return json.loads(path.read_text())
            except ValueError:
                pass
        time.sleep(0.02)
    raise AssertionError(f"{path} did not appear within {timeout_s} s")


def checkpoint_step(run_dir: Path, name: str = "fcs_checkpoint.bin") -> int:
    """The step of the flight computer's newest checkpoint in run_dir (-1: none yet)."""
    from fcs.app.checkpoint import CheckpointError, read_checkpoint
    try:
        return int(read_checkpoint(run_dir / name)[1]["step"])
    except (CheckpointError, KeyError, ValueError):
        return -1


def wait_for_step(run_dir: Path, step: int, timeout_s: float = 120.0, name: str = "fcs_checkpoint.bin",
                  alive=None) -> int:
    """Until the flight computer's checkpoint (written at 1 Hz of its ticks: steps 500, 1500, ...)
    says it has run `step`: an event of the run itself, whatever the machine's speed. Returns the step.
    alive(): optional, False stops the wait (the run ended)."""
    deadline = time.monotonic() + timeout_s
    while True:
        k = checkpoint_step(run_dir, name)
        if k >= step:
            return k
        if time.monotonic() > deadline or (alive is not None and not alive()):
            raise AssertionError(f"{run_dir / name} did not reach step {step} within {timeout_s} s (at {k})")
        time.sleep(0.005)


@contextlib.contextmanager
def hsv_running(*args: str, run_dir: Path) -> Iterator[tuple[subprocess.Popen, dict]]:
    """`hsv *args` in the background, yielded as (process, pids.json) once both processes are up
    (pids.json and fcs.ready in run_dir); killed if it still runs when the block ends (the block
    waits for it, e.g. with communicate())."""
    p = hsv_background(*args)
    try:
        pids = wait_for_file(run_dir / "pids.json")
        wait_for_file(run_dir / "fcs.ready")
        yield p, pids
    finally:
        if p.poll() is None:
            p.kill()


def wait_for_flight_step(run_dir: Path, step: int, timeout_s: float = 120.0) -> int:
    """Wait until the flight computer has flown `step` (wait_for_step on its checkpoint)."""
    return wait_for_step(run_dir, step, timeout_s)


def load(run_dir: Path) -> tuple[dict, dict]:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    with np.load(run_dir / "history.npz") as z:
        hist = {k: z[k] for k in z.files}
    return metrics, hist


def assert_same_history(a: dict, b: dict, keys=None) -> None:
    keys = keys or sorted(set(a) & set(b))
    assert keys
    for k in keys:
        assert a[k].shape == b[k].shape, (k, a[k].shape, b[k].shape)
        assert np.array_equal(a[k], b[k], equal_nan=True), (k, np.nanmax(np.abs(a[k] - b[k])))


def attacked_lockstep_run(tmp_path: Path, duration_s: float, attack, extra: tuple = (),
                          pause_fcs: bool = False) -> tuple[dict, dict, dict]:
    """A clean lockstep fig2 run, then the same run while attack(run_dir, key, send) sends datagrams
    to the plant's port (send(datagram)). Returns (metrics of the attacked run, its history, the
    clean history); the attacked run must end normally. pause_fcs: the flight computer is stopped
    (SIGSTOP) once it is flying and until the attack is over, so the run cannot end before every
    datagram of the attack has reached the plant, however fast the machine (lockstep: the plant waits,
    resending, and reads its socket meanwhile)."""
    import os
    import signal
    import socket

    from fcs.icd.key_file import load_key_file
    args = ("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", str(duration_s), "--no-plots",
            "--telemetry", "off", *extra)
    hsv(*args, "--out", str(tmp_path / "clean"))
    run = tmp_path / "attacked"
    p = hsv_background(*args, "--out", str(run))
    try:
        pids = wait_for_file(run / "pids.json")
        key = load_key_file(run / "link.key")
        if pause_fcs:
            wait_for_step(run, 500, alive=lambda: p.poll() is None)   # flying
            os.kill(pids["fcs"], signal.SIGSTOP)
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
                attack(run, key, lambda d: sock.sendto(d, ("127.0.0.1", pids["plant_port"])))
        finally:
            if pause_fcs:
                os.kill(pids["fcs"], signal.SIGCONT)
        out, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    m, attacked = load(run)
    _, clean = load(tmp_path / "clean")
    return m, attacked, clean
