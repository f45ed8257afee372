"""The distributed engine: an embedded Dask LocalCluster, or an existing cluster by address.

Embedded (no scheduler address): LocalCluster(processes=True, threads_per_worker=1, n_workers =
`workers` (default: the machine's cores)), scheduler and workers on 127.0.0.1 with ephemeral ports,
dashboard off unless asked. SIGINT is ignored while the worker processes are spawned, so a Ctrl-C at
the terminal (sent to the whole process group) reaches only the campaign, which then stops cleanly.
Existing cluster: Client(address) (`dask scheduler` + `dask worker ADDRESS` on other machines).

`map_unordered` keeps a bounded window of tasks in flight (2 x the cluster's threads, at least 4),
streams results as they complete (distributed.as_completed, a future .add()-ed as it is submitted), hands each to `on_result` in
the calling thread and releases it, and stops submitting when `should_stop()` says so (in-flight
tasks are cancelled). A worker that dies mid-task has its task re-run elsewhere by the scheduler
(at-least-once); the caller keys its rows by run index (exactly-once rows).
"""
from __future__ import annotations

import hashlib
import logging
import os
import platform
import signal
import time
from functools import lru_cache
from importlib import metadata
from pathlib import Path

LOCAL_HOST = "127.0.0.1"
# Dask settings of the embedded cluster. A run is one CPU-bound Python thread; by default every
# worker also samples its stack every 10 ms (the profiler), every process wakes its event loop every
# 20 ms and the scheduler steals work every 100 ms: together about 0.10 cores of this 2-core machine
# with nothing running, 0.04 with these settings (measured; the same settings suit `dask worker`
# processes of an existing cluster: DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False etc.).
EMBEDDED_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.scheduler.work-stealing": False,
}


class EngineError(RuntimeError):
    """The cluster cannot be started or reached, or its workers cannot run this campaign."""


@lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 over the project's source (fcs/ and sim_bridge/ .py, .toml, .xml; not the dialect module
    generated at first use in fcs/icd/_generated/): workers must fly the same code as the campaign that
    sends them runs, or the table would not be reproducible."""
    import fcs
    import sim_bridge
    h = hashlib.sha256()
    for pkg in (fcs, sim_bridge):
        root = Path(pkg.__file__).parent
        for p in sorted(root.rglob("*")):
            rel = p.relative_to(root).parts
            skip = "__pycache__" in rel or any(part.startswith("_generated") for part in rel)
            if p.suffix in (".py", ".toml", ".xml") and p.is_file() and not skip:
                h.update(str(p.relative_to(root.parent)).encode())
                h.update(p.read_bytes())
    return h.hexdigest()


def worker_environment() -> dict:
    """Run on every worker before the campaign (also warms up the imports of a run and loads the compiled
    kernels, once per worker: no run compiles or loads them)."""
    import numpy
    import sim_bridge.tools.campaign.task  # noqa: F401 - import cost paid once, before the first run
    from fcs.law.kernels.kset import FLIGHT, LAW
    from sim_bridge.plant.kernels.kset import PLANT
    kernels = {"law": LAW.load_for_process(FLIGHT), "plant": PLANT.load_for_process()}
    try:
        version = metadata.version("hsv-hil")
    except metadata.PackageNotFoundError:
        version = None
    return {"pid": os.getpid(), "host": platform.node(), "python": platform.python_version(),
            "numpy": numpy.__version__, "hsv_hil": version, "source_digest": source_digest(), "kernels": kernels}


class Engine:
    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 dashboard: bool = False) -> None:
        self.scheduler = scheduler
        self.n_workers = workers or os.cpu_count() or 1
        self.dashboard = dashboard
        self.cluster = None
        self.client = None
        self._config = None

    def __enter__(self) -> "Engine":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:
        self._start()
        from sim_bridge.tools.campaign.worker_kernels import KernelWarmUp
        self.client.register_plugin(KernelWarmUp(), name=KernelWarmUp.name)   # every worker, late joiners too

    def _start(self) -> None:
        from distributed import Client, LocalCluster
        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise EngineError(f"cannot connect to the Dask scheduler at {self.scheduler}: {exc}") from exc
            return
        import dask
        self._config = dask.config.set(EMBEDDED_CONFIG)
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
        try:
            self.cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                        host=LOCAL_HOST, scheduler_port=0,
                                        dashboard_address=f"{LOCAL_HOST}:0" if self.dashboard else None,
                                        worker_dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)

    @property
    def address(self) -> str:
        return self.client.scheduler.address

    @property
    def dashboard_link(self) -> str | None:
        if self.cluster is not None and not self.dashboard:
            return None
        try:
            return self.client.dashboard_link
        except (AttributeError, KeyError):
            return None

    def threads(self) -> int:
        return max(1, sum(self.workers().values()))

    def workers(self) -> dict[str, int]:
        """{worker address: threads} of the workers connected now."""
        return dict(self.client.nthreads())

    def wait_for_workers(self, n: int = 1, timeout_s: float = 60.0) -> None:
        try:
            self.client.wait_for_workers(n, timeout=timeout_s)
        except TimeoutError as exc:
            raise EngineError(f"no Dask worker joined the scheduler at {self.address} within {timeout_s:.0f} s") \
                from exc

    def check_workers(self) -> dict:
        """{worker address: environment}; EngineError if a worker runs other code than this process."""
        envs = self.client.run(worker_environment)
        mine = source_digest()
        for addr, env in envs.items():
            if env["source_digest"] != mine:
                raise EngineError(f"worker {addr} (host {env['host']}) runs a different hsv-hil source "
                                  f"(digest {env['source_digest'][:12]}, here {mine[:12]}): install the same "
                                  "version on every worker")
        return envs

    def map_unordered(self, fn, jobs, on_result, on_lost, should_stop, on_tick=None, key_prefix="hsv-run",
                      tick_s: float = 0.25) -> bool:
        """Run fn(payload) for every (index, payload) of `jobs`; returns False if stopped early.

        on_result(index, result) for every task that returned; on_lost(index, exception) for a task
        the cluster could not run (e.g. its worker died `allowed-failures` times); on_tick() about
        every tick_s.
        """
        from distributed import as_completed
        it = iter(jobs)
        pending: dict = {}
        completed = as_completed()          # futures added as they are submitted, emitted as they finish
        exhausted = False

        window = [max(4, 2 * self.threads()), time.monotonic()]

        def fill() -> None:
            nonlocal exhausted
            if time.monotonic() - window[1] >= 1.0:      # the cluster may grow or shrink
                window[:] = [max(4, 2 * self.threads()), time.monotonic()]
            while not exhausted and len(pending) < window[0]:
                try:
                    index, payload = next(it)
                except StopIteration:
                    exhausted = True
                    return
                fut = self.client.submit(fn, payload, key=f"{key_prefix}-{index:07d}", pure=False, retries=0)
                pending[fut] = index
                completed.add(fut)

        fill()
        last_tick = 0.0
        while pending:
            if should_stop():
                self.client.cancel(list(pending))
                return False
            _wait_ready(completed, tick_s)
            for fut in completed.next_batch(block=False):
                index = pending.pop(fut)
                if fut.status == "finished":
                    result = fut.result()
                    fut.release()
                    on_result(index, result)
                else:
                    exc = fut.exception() if fut.status == "error" else RuntimeError(fut.status)
                    fut.release()
                    on_lost(index, exc)
            fill()
            now = time.monotonic()
            if on_tick is not None and now - last_tick >= tick_s:
                last_tick = now
                on_tick()
        return True

    def close(self) -> None:
        quiet = logging.getLogger("distributed")
        level = quiet.level
        quiet.setLevel(logging.CRITICAL)  # closing a cluster with cancelled tasks logs noise, not news
        try:
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            quiet.setLevel(level)
            self.client = self.cluster = None
            if self._config is not None:
                self._config.__exit__(None, None, None)
                self._config = None


def _wait_ready(completed, timeout_s: float) -> None:
    """Until `completed` (a distributed.as_completed) has a finished future or `timeout_s` passed: its
    thread condition is notified after each finished future is queued, so the check inside it cannot
    miss one (as_completed's own iterator waits the same way, without a caller's tick)."""
    with completed.thread_condition:
        if not completed.has_ready():
            completed.thread_condition.wait(timeout=timeout_s)


def _main_thread() -> bool:
    import threading
    return threading.current_thread() is threading.main_thread()
