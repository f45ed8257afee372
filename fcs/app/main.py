"""`fcs`: the flight-computer process (observer + PI + DSC at a fixed rate on the executive).

Reads its mission from a scenario TOML (only name, duration_s, dt_s, [commands] and [fcs]; it knows
nothing of the plant), speaks first to the plant at 127.0.0.1:--plant-port with a signed HEARTBEAT,
then closes the loop over MAVLink 2. Writes fcs_history.npz, fcs_summary.json and fcs_perf.npz into
--run-dir; logs to stdout. Exit codes: 0 done or stopped by SIGINT/SIGTERM, 1 link failure, 2 bad input.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

from fcs.icd.key_file import KeyFileError, load_key_file  # noqa: E402
from fcs.law.mission import MissionError, load_mission  # noqa: E402
from fcs.runtime.process.options import (StartupError, add_common_arguments, apply_realtime_settings,  # noqa: E402
                                      check_positive, telemetry_sinks)
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, Log, StopFlag, write_json_atomic  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fcs", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True,
                   help="scenario TOML path (e.g. sim_bridge/scenarios/fig6.toml): the flight computer reads "
                        "its commands, gains and estimator from it")
    add_common_arguments(p, peer="plant", rrd_name="fcs.rrd", spin_margin_us=1000.0,
                         spin_note=": the whole period, the flight computer owns a core as on a HIL rig; "
                                   "a smaller margin shares the CPU but wakes on cold caches")
    p.add_argument("--config", help="TOML of gain overrides (same keys as the scenario's [fcs] table), applied last")
    p.add_argument("--plant-port", type=int, default=14600, help="the plant's UDP port on 127.0.0.1 (default 14600)")
    p.add_argument("--port", type=int, default=0, help="own UDP port on 127.0.0.1 (default 0: any free port)")
    p.add_argument("--control-budget-us", type=float, default=300.0,
                   help="time budget of the 1 kHz control task; runs over it are counted as overruns (default 300)")
    p.add_argument("--estimator-budget-us", type=float, default=650.0,
                   help="time budget of the slow estimator task (the UKF's 50 Hz correction, about 450 us; "
                        "default 650, with the control task's it must fit one period)")
    p.add_argument("--sensor-timeout-ms", type=float, default=20.0,
                   help="realtime: safe mode after this long without a valid sensor sample (default 20)")
    p.add_argument("--idle-timeout-s", type=float, default=10.0,
                   help="give up when the plant has been silent this long (default 10)")
    p.add_argument("--phase-us", type=float, default=250.0,
                   help="realtime: run each cycle this long after the plant's sample grid (default 250); "
                        "fcs_summary.json's sample_arrival_after_grid_us shows how late samples arrive, and "
                        "a sample later than this waits for the next cycle (counted as a late sample)")
    p.add_argument("--resume", nargs="?", const="", metavar="CHECKPOINT",
                   help="warm restart: restore the adaptive state from CHECKPOINT (default RUN_DIR/fcs_checkpoint.bin) "
                        "and take over control from the live plant")
    p.add_argument("--no-checkpoint", action="store_true",
                   help="do not write RUN_DIR/fcs_checkpoint.bin (default: written atomically at 1 Hz)")
    p.add_argument("--no-blueprint", action="store_true",
                   help="do not send the fcs-only dashboard (the plant sends the whole run's one)")
    return p


def _apply_config(mission, path):
    """The mission with the gain overrides of the TOML file at `path` applied (checked)."""
    from dataclasses import replace

    from fcs.law.config import ConfigError, load_config
    from fcs.law.mission import read_toml
    try:
        cfg = load_config(read_toml(path), mission.fcs)
    except ConfigError as exc:
        raise MissionError(f"{path}: {exc}") from exc
    return replace(mission, fcs=cfg)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    log = Log("fcs")
    stop = StopFlag().install()
    try:
        mission = load_mission(args.scenario, args.duration)
        if args.config:
            mission = _apply_config(mission, args.config)
        key = load_key_file(args.key_file)
    except (MissionError, KeyFileError) as exc:
        print(f"fcs: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from fcs.app.checkpoint import CheckpointError, read_checkpoint
    ckpt_default = Path(args.run_dir) / "fcs_checkpoint.bin"
    checkpoint = None
    if args.resume is not None:
        try:
            checkpoint = read_checkpoint(args.resume or ckpt_default)
        except CheckpointError as exc:
            print(f"fcs: error: --resume: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        meta = checkpoint[1]
        if meta.get("mission") != mission.name or meta.get("estimator") != mission.fcs.estimator:
            print(f"fcs: error: --resume: the checkpoint is of mission {meta.get('mission')!r} with estimator "
                  f"{meta.get('estimator')!r}, not {mission.name!r} with {mission.fcs.estimator!r}", file=sys.stderr)
            return EXIT_BAD_INPUT
    args.checkpoint_path = None if args.no_checkpoint else str(ckpt_default)
    run_dir = Path(args.run_dir)
    rate_hz = int(round(1.0 / mission.dt_s))
    try:
        check_positive(args, ("sensor_timeout_ms", "idle_timeout_s", "control_budget_us", "estimator_budget_us"))
        sinks, rid = telemetry_sinks(args, run_dir, "fcs.rrd" if args.resume is None else "fcs-resumed.rrd")
        if rate_hz % args.telemetry_rate:
            raise StartupError(f"--telemetry-rate {args.telemetry_rate} must divide the loop rate {rate_hz} Hz")
    except StartupError as exc:
        print(f"fcs: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    run_dir.mkdir(parents=True, exist_ok=True)
    from fcs.runtime.executive import realtime as rt
    from fcs.runtime.executive.perf_io import save_perf
    from fcs.runtime.executive.schedule import ScheduleError
    from fcs.app.fcs_app import FcsApp, PlantSilent
    from fcs.app.recorder import save_npz
    factory = None
    if sinks.enabled:
        from fcs.app.telemetry import FcsTelemetry
        factory = lambda a: FcsTelemetry(a, sinks, rid, args.telemetry_rate, not args.no_blueprint)  # noqa: E731
    try:
        app = FcsApp(mission, args, key, log, stop.event, factory)
    except (OSError, ScheduleError) as exc:
        print(f"fcs: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    log(f"mission {mission.name}: estimator {mission.fcs.estimator}, {mission.n_steps} steps at "
        f"{app.rate_hz} Hz, mode {args.mode}, plant 127.0.0.1:{args.plant_port}, own port {app.ep.port}")
    if checkpoint is not None:
        app.resume(*checkpoint)
        log(f"resumed from the checkpoint of step {app.resumed_from_step}")
    if args.ready_file:
        write_json_atomic(args.ready_file, {"port": app.ep.port, "pid": os.getpid()})
    log("task table: " + ", ".join(f"{t.name} {t.rate_hz:g} Hz budget {t.budget_us:g} us" for t in app.tasks))
    prio = apply_realtime_settings(args, log)
    if app.tlm is not None:
        app.tlm.start()
        for problem in app.tlm.rec.problems:
            log(f"telemetry: {problem}")
    code = EXIT_OK
    reason = "done"
    try:
        with rt.LoopGc():
            if args.mode == "lockstep":
                app.run_lockstep()
            else:
                app.run_realtime()
    except PlantSilent as exc:
        log(f"error: {exc}")
        code, reason = EXIT_FAILED, "plant silent"
    finally:
        if stop.signal_name:
            reason = f"stopped by {stop.signal_name}"
        if prio is not None:
            rt.restore_priority(prio)
        if app.ckpt is not None:
            app.ckpt.close()
        if app.tlm is not None:
            for problem in app.tlm.close().get("problems", []):
                log(f"telemetry: {problem}")
        summary = app.summary()
        summary["exit_reason"] = reason
        app.ep.close()
        suffix = "" if args.resume is None else "_resumed"
        save_npz(run_dir / f"fcs_history{suffix}.npz", app.rec.result())
        save_perf(run_dir / f"fcs_perf{suffix}.npz", app.exec.perf, app.tasks)
        write_json_atomic(run_dir / f"fcs_summary{suffix}.json", summary)
    ex = summary["executive"]
    log(f"{reason}: last step {summary['last_step']}, {ex['cycles_run']} cycles, overruns {ex['overruns']}, "
        f"slips {ex['slips']}, late samples {ex['late_samples']}, duplicates answered "
        f"{summary['duplicates_answered']}, safe-mode entries {summary['safe_mode_entries']}, "
        f"link rejects {summary['link_rejects']}")
    return code


if __name__ == "__main__":
    sys.exit(main())
