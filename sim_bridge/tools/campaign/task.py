"""What a Dask worker does for one campaign run: fly the scenario, compute its metrics, keep a
decimated history. Pure function of the payload (plus the wall-clock figures it reports).

payload: {"index", "mode" ("inprocess" | "lockstep"), "scenario" (the run's tables),
"history_rate_hz", "elevator_rate_from_s"}. An exception raised by the flight itself (the
flight computer or the plant) is a result: the run is recorded with `error` set and not retried,
because it would raise again. A lockstep run whose processes could not be started or did not finish
raises (sim_bridge.tools.campaign.lockstep_task.LinkRunError), so the engine runs it again later.
"""
from __future__ import annotations

import os
import socket
import time
import traceback

from sim_bridge.tools.campaign.run_metrics import decimate_history, run_metrics
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import scenario_from_dict


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"local:{socket.gethostname()}"


def history_every(dt_s: float, rate_hz: float) -> int:
    return max(1, int(round(1.0 / (rate_hz * dt_s))))


def run_flight(payload: dict) -> dict:
    t0 = time.perf_counter()
    c0 = time.thread_time()
    out = {"index": payload["index"], "metrics": {}, "history": {}, "error": None, "flight_wall_s": None,
           "worker": _worker_name(), "worker_pid": os.getpid()}
    sc = scenario_from_dict(payload["scenario"])
    if payload["mode"] == "lockstep":
        from sim_bridge.tools.campaign.lockstep_task import fly_lockstep
        hist, diverged, reason, flight_wall = fly_lockstep(payload["scenario"])
    else:
        try:
            r = run_inprocess(sc)
        except Exception as exc:  # noqa: BLE001 - a flight that raises is a recorded result
            out["error"] = f"{type(exc).__name__}: {exc} | {traceback.format_exc(limit=3)[-400:]}"
            out["task_wall_s"] = time.perf_counter() - t0
            out["cpu_s"] = time.thread_time() - c0
            return out
        hist, diverged, reason, flight_wall = r.history, r.diverged, r.divergence_reason, r.wall_s
    out["metrics"] = run_metrics(hist, sc, payload["mode"], diverged, reason, payload["elevator_rate_from_s"])
    out["history"] = decimate_history(hist, history_every(sc.dt_s, payload["history_rate_hz"]))
    out["flight_wall_s"] = flight_wall
    out["task_wall_s"] = time.perf_counter() - t0
    out["cpu_s"] = time.thread_time() - c0   # this thread's CPU: less than the wall time if the run waited
    return out
