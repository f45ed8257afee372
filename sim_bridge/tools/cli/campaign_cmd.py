"""`hsv campaign`: a Monte Carlo campaign of dispersed flights on Dask (embedded or an existing cluster)."""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from fcs.law.config import ConfigError
from fcs.law.values import ScenarioError
from fcs.runtime.process.option_fields import StartupError, add_options, check_ranges, option

HELP = ("Fly a Monte Carlo campaign (SPEC.toml: base scenario, runs, seed, dispersions, pass criteria) on an "
        "embedded Dask cluster or an existing one; writes results.parquet, report.md/json and plots.")

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


@dataclass(frozen=True)
class CampaignArgs:
    """The command's options, each declared once (fcs.runtime.process.option_fields: the parser and the
    range checks are built from the fields)."""

    spec: str | None = option(None, "the campaign spec file, or a built-in spec by name ({builtin}); optional with "
                              "--resume (the folder keeps a copy)", positional=True, nargs="?", metavar="SPEC.toml")
    out: str | None = option(None, "campaign folder (default: a new folder logs/<stamp>-campaign-<name>/)")
    scheduler: str | None = option(None, "an existing Dask cluster, e.g. tcp://127.0.0.1:8786 (default: an embedded "
                                   "LocalCluster)", metavar="ADDRESS")
    workers: int | None = option(None, "worker processes of the embedded cluster, one thread each (default: the "
                                 "cores, {cores} here)", range=(1, math.inf), range_text="at least 1")
    resume: str | None = option(None, "continue the campaign in DIR: runs already in its table are skipped",
                                metavar="DIR")
    dashboard: bool = option(False, "serve the Dask dashboard of the embedded cluster on 127.0.0.1 (a free port; the "
                             "link is printed)")
    bench: bool = option(False, "instead of a campaign: measure throughput with 1 and 2 workers, scaling efficiency "
                         "and the engine's overhead per run (prints figures, writes campaign_bench.json)")
    bench_runs: int | None = option(None, "--bench: runs per worker for each measurement (default 8)")
    bench_duration: float = option(60.0, "--bench: simulated seconds of each benchmark flight (default 60)")


def add_arguments(p) -> None:
    add_options(p, CampaignArgs, builtin=", ".join(_builtin_specs()), cores=str(os.cpu_count()))


def _builtin_specs() -> list[str]:
    folder = resources.files("sim_bridge.tools.campaign") / "specs"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def _error(msg: str) -> int:
    print(f"hsv: error: {msg}", file=sys.stderr)
    return EXIT_BAD_INPUT


def main(args) -> int:
    try:
        check_ranges(args, CampaignArgs)
    except StartupError as exc:
        return _error(str(exc))
    if args.scheduler and args.workers is not None:
        return _error("--workers sets the size of the embedded cluster; an existing cluster (--scheduler) has its own")
    if args.bench and (args.scheduler or args.resume or args.spec):
        return _error("--bench measures embedded clusters of 1 and 2 workers on its own flights; it takes no SPEC, "
                      "--scheduler or --resume")
    if args.bench:
        from sim_bridge.tools.campaign.bench import main_bench
        return main_bench(args)
    if args.spec is None and args.resume is None:
        return _error("give a campaign spec (SPEC.toml) or --resume DIR")
    if args.resume and args.out:
        return _error("--resume DIR continues the campaign in DIR; --out does not apply")
    if args.out and not (Path(args.out) / "campaign.json").exists():
        from sim_bridge.tools.cli.rundir import RunDirError, check_out_dir
        try:
            check_out_dir(args.out)      # before dask is imported and every run of the spec is checked (seconds)
        except RunDirError as exc:
            return _error(str(exc))
    from sim_bridge.tools.campaign.engine import EngineError
    from sim_bridge.tools.campaign.orchestrate import Options, execute, open_new, open_resume
    from sim_bridge.tools.campaign.spec import SpecError
    try:
        if args.resume:
            spec, folder = open_resume(args.resume, args.spec)
        else:
            spec, folder = open_new(args.spec, args.out)
    except (SpecError, ScenarioError, ConfigError, ValueError) as exc:
        return _error(str(exc))
    try:
        return execute(spec, folder, Options(args.scheduler, args.workers, args.dashboard))
    except EngineError as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
