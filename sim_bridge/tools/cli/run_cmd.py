"""`hsv run`: fly a scenario (in process, or as two processes over MAVLink) and write its run folder.

Every input is checked before anything is created: the scenario (both sides), --faults, both
processes' options as they will be passed (sim_bridge.tools.cli.two_process.check_process_options)
and --out (a fresh folder: sim_bridge.tools.cli.rundir). A refusal exits 2, naming the key or the
option, with no run folder, no key and no process left behind.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from fcs.law.config import ConfigError
from fcs.runtime.process.files import RUN_UMASK
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT
from sim_bridge.tools.cli import remote_fcs
from sim_bridge.tools.cli.run_results import finish
from sim_bridge.tools.cli.rundir import RunDirError, check_out_dir, new_run_dir
from sim_bridge.tools.cli.telemetry_args import add_telemetry_arguments, serve_address
from sim_bridge.tools.cli.two_process import check_process_options, run_two_process
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.faults.spec import FaultSpecError, parse_fault_spec
from sim_bridge.tools.scenario import ScenarioError, load_scenario, write_resolved_scenario

HELP = "Fly a scenario and write metrics.json, history.npz and plots into a run folder under logs/."


def add_arguments(p) -> None:
    p.add_argument("--scenario", required=True,
                   help="built-in scenario name (fig2..fig7, see `hsv scenarios`) or path to a scenario TOML file")
    p.add_argument("--mode", choices=("inprocess", "lockstep", "realtime"), default="inprocess",
                   help="inprocess: one process, plant and flight computer in one loop (default); "
                        "lockstep / realtime: two processes over MAVLink UDP")
    p.add_argument("--out", help="run folder (default: a new folder under logs/)")
    p.add_argument("--duration", type=float, help="override the scenario's duration [s]")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--keep-parts", action="store_true",
                   help="lockstep/realtime: keep each process's history and recording (plant_history.npz, "
                        "fcs.rrd, ...) beside the merged history.npz and run.rrd (default: removed once "
                        "the merge is verified)")
    add_telemetry_arguments(p)
    add_passthrough_arguments(p)
    p.add_argument("--faults", metavar="SPEC",
                   help="lockstep/realtime: put the seeded UDP fault proxy between the processes, e.g. "
                        "loss=0.05,dup=0.02,reorder=0.01,corrupt=0.01,delay_ms=2,outage=20:0.5,seed=1 "
                        "(up./down. prefixes for one direction); with --standby, on the primary's link only")
    p.add_argument("--standby", action="store_true",
                   help="lockstep/realtime: a second flight computer, the hot standby (lane B, `fcs --standby`), "
                        "runs the same law on every sample and takes over when the primary's commands stop")
    remote_fcs.add_arguments(p)


def add_passthrough_arguments(p) -> None:
    p.add_argument("--plant-arg", action="append", default=[], dest="plant_args", metavar="ARG",
                   help="pass one more option to the sim-bridge process (repeatable), e.g. --plant-arg=--resend-ms=2")
    p.add_argument("--fcs-arg", action="append", default=[], dest="fcs_args", metavar="ARG",
                   help="pass one more option to the fcs process (repeatable; both lanes with --standby), e.g. "
                        "--fcs-arg=--spin-margin-us=600")
    p.add_argument("--standby-arg", action="append", default=[], dest="standby_args", metavar="ARG",
                   help="pass one more option to the standby fcs only (repeatable, after --fcs-arg), e.g. "
                        "--standby-arg=--telemetry=rrd")


def overrides(args) -> dict:
    """Top-level scenario overrides from the command line."""
    o = {"duration_s": args.duration}
    if getattr(args, "rate", None):
        o["dt_s"] = 1.0 / args.rate
    return o


def load_checked(args):
    try:
        return load_scenario(args.scenario, **overrides(args))
    except (ScenarioError, ConfigError) as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return None


def refusal(sc, args) -> str | None:
    """Why this run cannot start (the message names the key or option), or None; creates nothing."""
    if getattr(args, "standby", False) and args.mode == "inprocess":
        return "--standby needs --mode lockstep or realtime (a standby is a second process)"
    if getattr(args, "serve", None):
        try:
            serve_address(args.serve)
        except ValueError as exc:
            return str(exc)
    problem = remote_fcs.refusal(args)
    if problem:
        return problem
    if args.faults:
        if args.mode == "inprocess":
            return "--faults needs --mode lockstep or realtime (there is no link in process)"
        try:
            parse_fault_spec(args.faults)
        except FaultSpecError as exc:
            return f"--faults: {exc}"
    if args.mode != "inprocess":
        problem = check_process_options(sc, args, Path(args.out or logs_placeholder()))
        if problem:
            return problem
    try:
        if args.out:
            check_out_dir(args.out)
    except RunDirError as exc:
        return str(exc)
    return None


def load_kernels(sc) -> None:
    """The compiled kernels this in-process run flies, loaded before its loop, one line each (as the
    fcs and sim-bridge processes do)."""
    if sc.fcs.kernels == "compiled":
        from fcs.law.kernels.kset import LAW, modules_for
        print(LAW.load_for_process(modules_for(sc.fcs)))
    if sc.plant_kernels == "compiled":
        from sim_bridge.plant.kernels.kset import PLANT
        print(PLANT.load_for_process())


def logs_placeholder() -> str:
    return os.path.join("logs", "RUN")


def main(args) -> int:
    sc = load_checked(args)
    if sc is None:
        return EXIT_BAD_INPUT
    problem = refusal(sc, args)
    if problem:
        print(f"hsv: error: {problem}; nothing was started or written", file=sys.stderr)
        return EXIT_BAD_INPUT
    os.umask(RUN_UMASK)  # the run folder 0750, its files 0640 at most (the key, tlogs, checkpoint: 0600)
    try:
        run_dir = new_run_dir(f"{sc.name}-{args.mode}", args.out)
    except RunDirError as exc:
        print(f"hsv: error: {exc}; nothing was started or written", file=sys.stderr)
        return EXIT_BAD_INPUT
    write_resolved_scenario(args.scenario, run_dir / "scenario.toml", **overrides(args))
    if args.mode == "inprocess":
        load_kernels(sc)
        result = run_inprocess(sc)
        return finish(sc, result, run_dir, not args.no_plots)
    return run_two_process(sc, args, run_dir)
