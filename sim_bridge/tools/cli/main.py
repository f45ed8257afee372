"""`hsv`: the testbed's command-line tool (run scenarios, list them, benchmark, timing, ...)."""
from __future__ import annotations

import argparse
import sys

from sim_bridge.tools.cli import (bench_cmd, campaign_cmd, collect_cmd, compare_cmd, dialect_cmd, kernels_cmd, keygen_cmd,
                                  run_cmd, scenarios_cmd, screenshot_cmd, timing_cmd, tlog_cmd)

COMMANDS = {
    "run": run_cmd,
    "collect": collect_cmd,
    "scenarios": scenarios_cmd,
    "bench": bench_cmd,
    "timing": timing_cmd,
    "keygen": keygen_cmd,
    "screenshot": screenshot_cmd,
    "compare-observers": compare_cmd,
    "dialect": dialect_cmd,
    "tlog": tlog_cmd,
    "campaign": campaign_cmd,
    "kernels": kernels_cmd,
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hsv",
        description="HIL-style testbed: observer-based dynamic surface control of a hypersonic "
                    "vehicle (winged-cone model, Mach 15, 110,000 ft).")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, mod in COMMANDS.items():
        sp = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.main)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args._run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
