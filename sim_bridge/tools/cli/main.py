"""`hsv`: the testbed's command-line tool (run scenarios, list them, benchmark, timing, ...)."""
from __future__ import annotations

import argparse
import sys

from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT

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


def _bad_input_errors() -> tuple[type[BaseException], ...]:
    """What a sub-command raises on input it cannot use (a folder, a file, a key, a value): each an
    error of the user's, said in one line (exit 2), never a traceback."""
    from fcs.icd.key_file import KeyFileError
    from fcs.law.config import ConfigError
    from fcs.law.values import ScenarioError
    from fcs.runtime.process.files import UnsafeFileError
    from fcs.runtime.process.options import StartupError
    from sim_bridge.tools.cli.rundir import RunDirError
    return RunDirError, UnsafeFileError, KeyFileError, ScenarioError, ConfigError, StartupError


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except _bad_input_errors() as exc:
        print(f"hsv {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
