"""`hsv compare-observers`: every estimator on fig6 and fig7, nominal and corner plant; table and plots."""
from __future__ import annotations

import sys

from fcs.law.config import ConfigError
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from sim_bridge.tools.cli.rundir import new_run_dir
from sim_bridge.tools.scenario import ScenarioError
from sim_bridge.plant.sensors import PRESET_NAMES

HELP = ("Compare the estimators (truth, smo-model, smo-nn, ukf, ukf+ins) on fig6 and fig7, nominal and "
        "paper-corner plant; writes compare.md, compare.json and PNG plots into a run folder.")



def add_arguments(p) -> None:
    p.add_argument("--sensors", choices=PRESET_NAMES, default="ideal",
                   help="sensor preset for every run (default ideal: the paper's perfect sensors)")
    p.add_argument("--out", help="run folder (default: a new folder under logs/)")
    p.add_argument("--duration", type=float, help="override the scenarios' duration [s] (default 60)")
    p.add_argument("--workers", type=int, default=2,
                   help="worker processes of the embedded Dask cluster (default 2, one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786 (default: an embedded one)")
    p.add_argument("--seed", type=int, default=1, help="sensor noise seed, the same for every run (default 1)")


def main(args) -> int:
    if args.duration is not None and not args.duration > 0:
        print(f"hsv: error: --duration must be positive, got {args.duration}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.workers < 1 or args.seed < 0:
        print("hsv: error: --workers must be >= 1 and --seed >= 0", file=sys.stderr)
        return EXIT_BAD_INPUT
    run_dir = new_run_dir(f"compare-{args.sensors}", args.out)
    from sim_bridge.tools.campaign.engine import EngineError  # dask: only when comparing
    from sim_bridge.tools.compare.campaign import run_comparison  # matplotlib, filterpy: only when comparing
    try:
        summary = run_comparison(run_dir, args.sensors, args.duration, args.workers, args.seed,
                                 scheduler=args.scheduler)
    except (ScenarioError, ConfigError, ValueError) as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except EngineError as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print((run_dir / "compare.md").read_text(), end="")
    print(f"compare-observers: {summary['runs']} runs in {summary['wall_s']:.1f} s on "
          f"{summary['workers']} worker(s); written to {run_dir}")
    return EXIT_OK
