"""`hsv bench`: speed of the controller, observer, plant and closed loops (prints a table, writes bench.json)."""
from __future__ import annotations

from sim_bridge.tools.cli.rundir import new_run_dir, write_json

HELP = "Benchmark the controller, observer and plant steps and the closed loops; writes bench.json."


def add_arguments(p) -> None:
    p.add_argument("--out", help="run folder (default: a new folder under logs/)")
    p.add_argument("--steps", type=int, default=20000, help="steps per micro-benchmark (default 20000)")
    p.add_argument("--loop-seconds", type=float, default=20.0,
                   help="simulated seconds of each closed-loop benchmark (default 20)")
    p.add_argument("--no-link", action="store_true", help="skip the lockstep-over-UDP and telemetry benchmarks")


def main(args) -> int:
    run_dir = new_run_dir("bench", args.out)      # first: a bad --out is said before seconds of imports
    from sim_bridge.tools.bench.suite import format_bench, run_bench  # scipy, rerun: only for `hsv bench`
    results = run_bench(args.steps, args.loop_seconds, link=not args.no_link)
    write_json(run_dir / "bench.json", results)
    print(format_bench(results))
    print(f"  written                  {run_dir / 'bench.json'}")
    return 0
