"""A campaign from spec to report: check, open the folder, run on the engine, compact, report.

Folder layout (--out DIR, default logs/<stamp>-campaign-<name>/):
  campaign.json       the spec's tables, the base scenario's tables and the digest (what --resume reads)
  spec.toml           the spec file as given
  cluster.json        scheduler address, dashboard link, worker addresses and process ids
  progress.json       live counters (sim_bridge.tools.campaign.progress)
  parts/              one file per finished run until compaction (sim_bridge.tools.campaign.store)
  results.parquet     one row a run: run, seed, every dispersed value, every metric, pass_<criterion>,
                      pass, error, wall_s (the task), flight_wall_s (the flight alone), cpu_s (the
                      task's CPU time: below wall_s when the machine was busy), worker, worker_pid
  histories.parquet   each run's decimated time history
  report.md, report.json, envelopes.png, settling.png, pass_fail_map.png, runs/run-NNNNNN.toml
"""
from __future__ import annotations

import json
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from sim_bridge.tools.campaign.derive import check_campaign
from sim_bridge.tools.campaign.engine import Engine, source_digest
from sim_bridge.tools.campaign.report import build_report
from sim_bridge.tools.campaign.session import CampaignSession
from sim_bridge.tools.campaign.spec import CampaignSpec, SpecError, load_spec, parse_spec, spec_file
from sim_bridge.tools.campaign.store import ResultStore
from fcs.runtime.process.files import write_atomic
from sim_bridge.tools.cli.rundir import RunDirError, check_out_dir, new_run_dir, write_json

EXIT_OK, EXIT_INCOMPLETE, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
FORMAT = 1


@dataclass
class Options:
    scheduler: str | None = None
    workers: int | None = None
    dashboard: bool = False
    stream: object = None
    log_every_s: float = 10.0
    extra_info: dict = field(default_factory=dict)


def open_new(spec_path: str, out: str | None) -> tuple[CampaignSpec, Path]:
    if out is not None and (Path(out) / "campaign.json").exists():
        raise SpecError(f"{out} already holds a campaign: continue it with --resume {out}, or choose "
                        "another --out")
    if out is not None:
        try:
            check_out_dir(out)      # before the spec's every run is checked (seconds): a bad --out is said at once
        except RunDirError as exc:
            raise SpecError(str(exc)) from None
    spec = load_spec(spec_path)
    check_campaign(spec)
    try:
        folder = new_run_dir(f"campaign-{spec.name}", out)
    except RunDirError as exc:
        raise SpecError(str(exc)) from None
    write_json(folder / "campaign.json", {"format": FORMAT, "name": spec.name, "digest": spec.digest,
                                          "spec": spec.raw, "base_scenario": spec.base_raw,
                                          "source_digest": source_digest()})
    write_atomic(folder / "spec.toml", spec_file(spec_path).read_bytes())
    return spec, folder


def open_resume(folder: str, spec_path: str | None) -> tuple[CampaignSpec, Path]:
    folder = Path(folder)
    try:
        meta = json.loads((folder / "campaign.json").read_text())
    except (OSError, ValueError) as exc:
        raise SpecError(f"--resume {folder}: not a campaign folder (campaign.json: {exc})") from exc
    spec = parse_spec(meta["spec"], meta["name"], None, base_raw=meta["base_scenario"])
    if meta.get("source_digest") not in (None, source_digest()):
        raise SpecError(f"--resume {folder}: the campaign was started with other hsv-hil source code (digest "
                        f"{meta['source_digest'][:12]}, now {source_digest()[:12]}); its rows would not be "
                        "reproducible together: start a new campaign")
    if spec_path is not None:
        other = load_spec(spec_path)
        if other.digest != spec.digest:
            raise SpecError(f"--resume {folder}: {spec_path} (or its base scenario) differs from the spec the "
                            "campaign was started with; resume without SPEC, or start a new campaign")
    check_campaign(spec)
    return spec, folder


class _Stop:
    def __init__(self) -> None:
        self.signal: str | None = None
        self._old = {}

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handle)
        return self

    def _handle(self, signum, _frame) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signal.Signals(signum).name
        print(f"\ncampaign: {self.signal}: stopping after the runs in flight are cancelled "
              "(again to abort at once); finished runs are kept", file=sys.stderr)

    def __exit__(self, *exc) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def execute(spec: CampaignSpec, folder: Path, opts: Options) -> int:
    """Run every run not yet in `folder`; compact; write the report. Returns the exit code."""
    stream = opts.stream or sys.stdout
    t0 = time.monotonic()
    session = CampaignSession(spec, folder, stream, opts.log_every_s)
    info = {"engine": f"Dask scheduler {opts.scheduler}" if opts.scheduler else "embedded Dask LocalCluster"}
    completed = True
    with _Stop() as stop:
        try:
            if session.todo:
                with Engine(opts.scheduler, opts.workers, opts.dashboard) as eng:
                    eng.wait_for_workers(1)
                    envs = eng.check_workers()
                    info["workers"] = len(envs)
                    write_json(folder / "cluster.json", {
                        "scheduler": eng.address, "embedded": opts.scheduler is None,
                        "dashboard": eng.dashboard_link, "workers": {a: e["pid"] for a, e in envs.items()},
                        "hosts": sorted({e["host"] for e in envs.values()}),
                        "kernels": {a: e["kernels"] for a, e in envs.items()}})
                    print(f"campaign {spec.name}: {len(session.todo)} runs to fly ({len(session.done)} already "
                          f"done) on {len(envs)} worker(s), {info['engine']} at {eng.address}"
                          + (f"; dashboard {eng.dashboard_link}" if eng.dashboard_link else ""), file=stream)
                    info["startup_s"] = round(time.monotonic() - t0, 3)
                    completed = session.run(eng, lambda: stop.signal is not None)
                    info["timing"] = session.timing(local=opts.scheduler is None)
                    if session.departed_workers:
                        print(f"campaign: {len(session.departed_workers)} worker(s) left during the campaign "
                              f"(their runs in flight were run again elsewhere): "
                              f"{', '.join(session.departed_workers)}", file=sys.stderr)
        finally:
            session.progress.running = 0
            session.progress.close()
            n = session.store.compact()
            info["wall_s"] = round(time.monotonic() - t0, 2)
            info.update(opts.extra_info)
            rows, hists = load_tables(session.store)
            build_report(spec, folder, rows, hists, info)
    for i, why in session.lost[:10]:
        print(f"campaign: run {i} could not be run: {why}", file=sys.stderr)
    print(f"campaign {spec.name}: {n}/{spec.runs} runs in {folder}/results.parquet; report {folder}/report.md",
          file=stream)
    if not completed or stop.signal:
        print(f"campaign: stopped by {stop.signal}; {n} runs kept; continue with: hsv campaign --resume {folder}",
              file=stream)
        return EXIT_INTERRUPTED
    errors = sum(1 for r in rows if r.get("error"))
    if session.lost or n < spec.runs or errors:
        print(f"campaign: {len(session.lost)} run(s) lost, {errors} raised an error; lost runs are retried by "
              f"hsv campaign --resume {folder}", file=sys.stderr)
        return EXIT_INCOMPLETE
    return EXIT_OK


def load_tables(store: ResultStore) -> tuple[list[dict], dict[int, dict]]:
    res = store.read_results()
    if res is None:
        return [], {}
    return res.to_pylist(), store.histories_by_run()
