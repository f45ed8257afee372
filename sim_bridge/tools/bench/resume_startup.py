"""Benchmark of a cold restart: how long `fcs --resume` takes from its start to its first command.

    python -m sim_bridge.tools.bench.resume_startup [--repeat 3] [--out DIR]

Each repetition flies fig2 in real time (`hsv run`, telemetry on, as the kill test does), SIGKILLs the
flight computer once its checkpoint says it has run step 2,500 (an event of the run, not a sleep),
starts `fcs --resume` with the killed process's own command line at once (as a supervisor would), and
reads the resumed process's start-up marks (fcs.app.startup: CLOCK_MONOTONIC, one clock for every
process) against this process's clock just before the start:

  interpreter_ms     Popen to the first statement of fcs.app.main (interpreter, site, the venv's .pth)
  imports_ms         the module imports of fcs.app.main (numpy is about half on a quiet machine)
  inputs_ms          mission, key file, checkpoint read
  kernels_ms         numba's import and the compiled law's cache load (fcs.law.kernels; 0 with kernels = "reference")
  node_ms            link, law, executive, checkpoint writer, deferred telemetry built
  first_sample_ms    ready file to the first sample (its HEARTBEAT to the plant, the plant's next sample)
  first_command_ms   the first command sent: start -> commanding = `total_ms` (bound 1.5 s, issue 19)

Printed per repetition and as min/median (a shared machine: quote the min of a quiet one).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fcs.app.checkpoint import CheckpointError, read_checkpoint

PHASES = ("imported", "inputs", "kernels", "node", "ready", "first_sample", "first_command")


def _wait(pred, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(0.005)
    raise RuntimeError(f"{what} within {timeout_s} s")


def _json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _step(path: Path) -> int:
    try:
        return int(read_checkpoint(path)[1]["step"])
    except (CheckpointError, KeyError, ValueError, OSError):
        return -1


def one_restart(run: Path, kill_step: int = 2500) -> dict:
    """One run with a kill and a cold restart; the resumed process's start-up figures [ms]."""
    hsv = subprocess.Popen([sys.executable, "-m", "sim_bridge.tools.cli.main", "run", "--scenario", "fig2",
                            "--mode", "realtime", "--duration", str(kill_step / 1000 + 4), "--no-plots",
                            "--out", str(run)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    resumed = None
    try:
        pids = _wait(lambda: _json(run / "pids.json"), 60, "no pids.json")
        _wait(lambda: (run / "fcs.ready").exists(), 60, "no fcs.ready")
        argv = [a.decode() for a in open(f"/proc/{pids['fcs']}/cmdline", "rb").read().split(b"\0")[:-1]]
        argv[argv.index("--ready-file") + 1] = str(run / "fcs-resumed.ready")
        _wait(lambda: _step(run / "fcs_checkpoint.bin") >= kill_step, 60, f"no checkpoint of step {kill_step}")
        os.kill(pids["fcs"], signal.SIGKILL)
        t_start = time.monotonic_ns()
        with open(run / "fcs-resumed.log", "wb") as log:
            resumed = subprocess.Popen([sys.executable, *argv[1:], "--resume"], stdout=log, stderr=subprocess.STDOUT)
        hsv.wait(120)
        resumed.wait(30)
    finally:
        for p in (hsv, resumed):
            if p is not None and p.poll() is None:
                p.kill()
    up = json.loads((run / "fcs_summary_resumed.json").read_text())["startup"]
    out = {"interpreter_ms": (up["t0_mono_ns"] - t_start) / 1e6}
    prev = 0.0
    for name in PHASES:
        out[f"{name}_ms"] = up[f"{name}_ms"] - prev
        prev = up[f"{name}_ms"]
    out["imports_ms"] = out.pop("imported_ms")
    out["total_ms"] = (up["first_command_mono_ns"] - t_start) / 1e6
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", help="keep the run folders here (default: a temporary folder)")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(args.out or tmp)
        rows = []
        for i in range(args.repeat):
            run = base / f"restart{i}"
            run.mkdir(parents=True, exist_ok=True)
            rows.append(one_restart(run))
            print(f"restart {i}: " + "  ".join(f"{k} {v:.1f}" for k, v in rows[-1].items()), flush=True)
    keys = list(rows[0])
    print("min     : " + "  ".join(f"{k} {min(r[k] for r in rows):.1f}" for k in keys))
    print("median  : " + "  ".join(f"{k} {statistics.median(r[k] for r in rows):.1f}" for k in keys))
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores: above 1 the figures include waiting for a CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
