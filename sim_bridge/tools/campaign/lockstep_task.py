"""One campaign run as the two processes over MAVLink: `hsv run --mode lockstep` in a folder of its own.

The project's two-process runner (sim_bridge.tools.cli.two_process) starts the plant on an ephemeral UDP
port and the flight computer against it, so any number of runs on one machine never collide. The
child is started in its own session (a Ctrl-C at the campaign's terminal does not cut a run short:
the campaign cancels runs itself) and dies with its worker (sim_bridge.tools.campaign.child_guard: SIGTERM,
on which `hsv run` stops both processes). The run folder is removed afterwards unless
HSV_CAMPAIGN_KEEP_RUNS is set.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tomli_w import dumps

from sim_bridge.app.history import load_history

TIMEOUT_S = 3600.0


class LinkRunError(RuntimeError):
    """A lockstep run that did not produce a complete result (the engine runs it again)."""


def fly_lockstep(scenario: dict):
    """(history, diverged, reason, wall_s) of a lockstep run of `scenario`."""
    work = Path(tempfile.mkdtemp(prefix="hsv-campaign-run-"))
    try:
        path = work / "scenario.toml"
        path.write_text(dumps(scenario))
        run_dir = work / "run"
        argv = [sys.executable, "-m", "sim_bridge.tools.campaign.child_guard", str(os.getpid()), "--",
                sys.executable, "-m", "sim_bridge.tools.cli.main", "run", "--scenario", str(path), "--mode", "lockstep",
                "--out", str(run_dir), "--no-plots", "--telemetry", "off"]
        env = dict(os.environ, MAVLINK20="1", HSV_LOGS_DIR=str(work))
        t0 = time.perf_counter()
        with open(work / "hsv.log", "wb") as log:
            proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                    start_new_session=True)
            try:
                rc = proc.wait(TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                raise LinkRunError(f"lockstep run did not finish in {TIMEOUT_S:.0f} s")
        wall = time.perf_counter() - t0
        if rc not in (0, 3):
            tail = (work / "hsv.log").read_text(errors="replace")[-1500:]
            raise LinkRunError(f"hsv run --mode lockstep exited {rc}: {tail}")
        try:
            m = json.loads((run_dir / "metrics.json").read_text())
            hist = load_history(run_dir / "history.npz")
        except (OSError, ValueError) as exc:
            raise LinkRunError(f"lockstep run left no complete result: {exc}") from exc
        if m.get("stopped_by"):
            raise LinkRunError(f"lockstep run was stopped by {m['stopped_by']}")
        return hist, bool(m.get("diverged")), m.get("divergence_reason", ""), wall
    finally:
        if not os.environ.get("HSV_CAMPAIGN_KEEP_RUNS"):
            shutil.rmtree(work, ignore_errors=True)
