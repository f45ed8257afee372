"""Helpers for the campaign tests: a short dispersed spec, `hsv campaign` as a real command, an
existing Dask cluster started from the command line, and a bit-for-bit table comparison."""
from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

# Columns that say where and how fast a run went, not what it computed.
RUN_ENV_COLUMNS = ("wall_s", "flight_wall_s", "cpu_s", "worker", "worker_pid")

SPEC = """\
[campaign]
name = "{name}"
base = "fig6"
runs = {runs}
seed = 20240611
mode = "{mode}"
description = "test campaign: short dispersed fig6 flights"

[scenario]
duration_s = {duration}

[[dispersion]]
dist = "box_scale"
scale = 1.0

[[dispersion]]
key = "initial.alpha_deg"
dist = "normal"
mean = 0.0
sigma = 0.4
low = -1.0
high = 1.0
op = "add"

[[dispersion]]
key = "commands.altitude_steps[0][1]"
dist = "uniform"
low = 10.0
high = 120.0

[[dispersion]]
key = "commands.altitude_steps[0][1]"
name = "altitude_step_sign"
dist = "choice"
values = [-1, 1]
op = "scale"

[[dispersion]]
key = "fcs.estimator"
dist = "choice"
values = ["smo-nn", "smo-model"]

[[dispersion]]
key = "sensors.seed"
dist = "integer"
low = 0
high = 100000

[[criterion]]
metric = "elevator_max_abs_deg"
max = 3.0

[[criterion]]
metric = "altitude_max_deviation_ft"
max = 12.0

[[criterion]]
metric = "diverged"
equals = false

[[criterion]]
metric = "elevator_rate_rms_degps"
max = 1.5

[report]
worst = 5
history_rate_hz = 20
"""


def write_spec(path: Path, runs: int = 40, duration: float = 3.0, mode: str = "inprocess",
               name: str = "t40") -> Path:
    path.write_text(SPEC.format(name=name, runs=runs, duration=duration, mode=mode))
    return path


def hsv_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "sim_bridge.tools.cli.main", *args]


def campaign(*args: str, timeout: float = 300.0, expect: int | None = 0) -> subprocess.CompletedProcess:
    r = subprocess.run(hsv_cmd("campaign", *args), capture_output=True, text=True, timeout=timeout)
    print(r.stdout[-3000:])
    print(r.stderr[-3000:], file=sys.stderr)
    if expect is not None:
        assert r.returncode == expect, (r.returncode, r.stderr[-3000:])
    return r


def campaign_background(*args: str) -> subprocess.Popen:
    """`hsv campaign` in its own process group (so a group SIGINT is what a terminal's Ctrl-C sends)."""
    return subprocess.Popen(hsv_cmd("campaign", *args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def wait_until(pred, timeout_s: float, what: str, proc: subprocess.Popen | None = None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        if proc is not None and proc.poll() is not None:
            out, err = proc.communicate()
            raise AssertionError(f"process exited {proc.returncode} while waiting for {what}: {err[-2000:]}")
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def progress_done(folder: Path) -> int:
    p = read_json(folder / "progress.json")
    return p["done"] if p else 0


def results(folder: Path):
    return pq.read_table(folder / "results.parquet")


def histories(folder: Path):
    return pq.read_table(folder / "histories.parquet")


def _bits(v):
    """A value with floats replaced by their bit pattern (so NaN == NaN and -0.0 != 0.0)."""
    if isinstance(v, float):
        return ("f", struct.pack("<d", v))
    if isinstance(v, list):
        return [_bits(x) for x in v]
    return v


def assert_tables_identical(a, b, ignore=RUN_ENV_COLUMNS, rows=None) -> None:
    """Same columns (names and types), same rows; every value bit for bit. `rows`: compare only these
    run indices (b must hold exactly them)."""
    if rows is not None:
        keep = np.isin(a.column("run").to_numpy(), np.asarray(sorted(rows)))
        a = a.filter(keep)
    cols = [c for c in a.column_names if c not in ignore]
    assert cols == [c for c in b.column_names if c not in ignore]
    assert a.num_rows == b.num_rows, (a.num_rows, b.num_rows)
    for c in cols:
        assert a.schema.field(c).type == b.schema.field(c).type, c
        if c.startswith(("h_", "V_", "t_s", "elevator_deg")) and a.schema.field(c).type.num_fields:
            for x, y in zip(a.column(c).to_pylist(), b.column(c).to_pylist()):
                assert np.asarray(x, np.float32).tobytes() == np.asarray(y, np.float32).tobytes(), c
            continue
        va, vb = a.column(c).to_pylist(), b.column(c).to_pylist()
        assert [_bits(v) for v in va] == [_bits(v) for v in vb], c


@contextmanager
def dask_cluster(tmp: Path, n_workers: int = 2):
    """`dask scheduler` and `dask worker` processes on 127.0.0.1 with free ports; yields the address."""
    from distributed import Client
    sched_file = tmp / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=open(tmp / "scheduler.log", "wb"))]
    try:
        info = wait_until(lambda: read_json(sched_file), 60, "the scheduler file", procs[0])
        address = info["address"]
        for k in range(n_workers):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "dask", "worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{k}", "--local-directory", str(tmp / f"w{k}")],
                stdout=subprocess.DEVNULL, stderr=open(tmp / f"worker{k}.log", "wb")))
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(n_workers, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
