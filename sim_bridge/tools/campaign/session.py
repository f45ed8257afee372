"""One session of a campaign on an engine: which runs are left, what each task gets, what happens
to each result as it arrives (row written, progress counted), and the session's throughput figures."""
from __future__ import annotations

import time
from pathlib import Path

from sim_bridge.tools.campaign.derive import derive_run
from sim_bridge.tools.campaign.machine import LoadMeter
from sim_bridge.tools.campaign.progress import Progress
from sim_bridge.tools.campaign.rows import column_types, make_row
from sim_bridge.tools.campaign.spec import CampaignSpec
from sim_bridge.tools.campaign.store import ResultStore
from sim_bridge.tools.campaign.task import run_flight


class CampaignSession:
    def __init__(self, spec: CampaignSpec, folder: Path, stream, log_every_s: float) -> None:
        self.spec = spec
        self.store = ResultStore(folder, column_types(spec))
        self.done = self.store.done_indices()
        self.todo = [i for i in range(spec.runs) if i not in self.done]
        self.progress = Progress(spec.name, spec.runs, len(self.done), folder / "progress.json", stream, log_every_s)
        self.plans: dict[int, tuple] = {}     # in flight: run index -> (seed, dispersed values)
        self.lost: list[tuple[int, str]] = []
        self.threads = 1
        self.seen_workers: set[str] = set()
        self.departed_workers: list[str] = []   # workers that left during the session (died, killed, lost)
        self.meter = LoadMeter()
        self.load: dict = {}
        self.acc = {"write_s": 0.0, "task_wall_s": 0.0, "task_cpu_s": 0.0, "flight_wall_s": 0.0, "rows": 0,
                    "first_submit": None, "last_row": None}

    def jobs(self):
        for i in self.todo:
            plan = derive_run(self.spec, i)
            self.plans[i] = (plan.seed, plan.values)
            yield i, {"index": i, "mode": self.spec.mode, "scenario": plan.scenario,
                      "history_rate_hz": self.spec.history_rate_hz,
                      "elevator_rate_from_s": self.spec.elevator_rate_from_s}

    def on_result(self, i: int, res: dict) -> None:
        seed, values = self.plans.pop(i)
        row = make_row(self.spec, i, seed, values, res)
        w0 = time.perf_counter()
        self.store.write(row, res.get("history") or {})
        a = self.acc
        a["write_s"] += time.perf_counter() - w0
        a["rows"] += 1
        a["task_wall_s"] += res.get("task_wall_s") or 0.0
        a["task_cpu_s"] += res.get("cpu_s") or 0.0
        a["flight_wall_s"] += res.get("flight_wall_s") or 0.0
        a["last_row"] = time.monotonic()
        self.progress.count(row["pass"], bool(row["error"]))
        self.progress.running = min(len(self.plans), self.threads)
        self.progress.update()

    def on_lost(self, i: int, exc: BaseException) -> None:
        self.plans.pop(i, None)
        self.lost.append((i, f"{type(exc).__name__}: {exc}"))
        self.progress.lost += 1

    def _poll_workers(self, engine) -> None:
        now = engine.workers()
        self.departed_workers += sorted(self.seen_workers - set(now) - set(self.departed_workers))
        self.seen_workers |= set(now)
        self.threads = max(1, sum(now.values()))

    def run(self, engine, should_stop) -> bool:
        """All runs left, on `engine`; False if stopped early."""
        self._poll_workers(engine)

        last_poll = [time.monotonic()]

        def on_tick() -> None:
            if time.monotonic() - last_poll[0] >= 1.0:   # a scheduler round trip: once a second is plenty
                last_poll[0] = time.monotonic()
                self._poll_workers(engine)
            self.progress.running = min(len(self.plans), self.threads)
            self.progress.update()

        self.progress.start()
        self.meter.start()
        self.acc["first_submit"] = time.monotonic()
        try:
            return engine.map_unordered(run_flight, self.jobs(), self.on_result, self.on_lost, should_stop, on_tick,
                                        key_prefix=f"hsv-run-{self.spec.digest[:8]}")
        finally:
            self.load = self.meter.stop()

    def timing(self, local: bool) -> dict:
        out = run_phase_timing(self.acc, self.load, self.threads, local)
        out["workers_seen"] = len(self.seen_workers)
        out["workers_departed"] = len(self.departed_workers)
        return out


def run_phase_timing(acc: dict, load: dict, threads: int, local: bool) -> dict:
    """Throughput and engine overhead of this session's runs (first submission to last row written).

    engine_overhead_per_run_s: the time a worker thread was not inside a run, per run
    ((run phase x threads - sum of task wall times) / runs): scheduling, result transfer, and any wait
    for the driver (which writes the rows). other_load_cores: machine-wide busy cores not accounted for
    by the runs' and the driver's CPU (embedded clusters only; about 0 on a quiet machine).
    """
    n = acc["rows"]
    if not n or acc["last_row"] is None:
        return {"runs": n}
    phase = acc["last_row"] - acc["first_submit"]
    per_run = acc["task_wall_s"] / n
    overhead = (phase * threads - acc["task_wall_s"]) / n
    out = {"runs": n, "threads": threads, "run_phase_s": round(phase, 3), "runs_per_s": round(n / phase, 4),
           "task_wall_mean_s": round(per_run, 4), "flight_wall_mean_s": round(acc["flight_wall_s"] / n, 4),
           "task_cpu_mean_s": round(acc["task_cpu_s"] / n, 4),
           "engine_overhead_per_run_s": round(overhead, 4),
           "engine_overhead_pct": round(100.0 * overhead / per_run, 3) if per_run > 0 else None,
           "row_write_mean_ms": round(1e3 * acc["write_s"] / n, 3), **load}
    if local and load.get("machine_busy_cores") is not None and load["interval_s"] > 0:
        ours = (acc["task_cpu_s"] + load["driver_cpu_s"]) / load["interval_s"]
        out["other_load_cores"] = round(load["machine_busy_cores"] - ours, 3)
    return out
