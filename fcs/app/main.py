"""`fcs`: the flight-computer process (observer + PI + DSC at a fixed rate on the executive).

Reads its mission from a scenario TOML (only name, duration_s, dt_s, [commands] and [fcs]; it knows
nothing of the plant), speaks first to the plant at 127.0.0.1:--plant-port with a signed HEARTBEAT,
then closes the loop over MAVLink 2. Writes fcs_history.npz, fcs_summary.json and fcs_perf.npz into
--run-dir (mode 0640; the checkpoint 0600), and keeps its replay state beside the key file
(KEY.replay-1-1.json, fcs.icd.replay_state); logs to stdout. Every input is checked before anything is
created. Exit codes: 0 done or stopped by SIGINT/SIGTERM, 1 link failure, 2 bad input.
"""
from __future__ import annotations

import os
import sys
from dataclasses import replace
from pathlib import Path

from fcs.app.checkpoint import CheckpointError, CheckpointWriter, read_checkpoint
from fcs.app.loops import PlantSilent, run_lockstep, run_realtime
from fcs.app.node import FCS_TASKS, FcsNode
from fcs.app.options import FcsOptions, StartupError, parse_options
from fcs.app.pacer import Pacer
from fcs.app.parameters import parameter_list
from fcs.app.plant_link import PlantLink
from fcs.icd.codec import FCS_COMPONENT_ID, FCS_SYSTEM_ID
from fcs.icd.key_file import KeyFileError, load_key_file
from fcs.icd.replay_state import ReplayKeeper, ReplayStateError, load_replay_state
from fcs.law.config import ConfigError, load_config, ukf_correction_period_steps
from fcs.law.mission import Mission, load_mission
from fcs.law.values import ScenarioError, read_toml
from fcs.runtime.executive import realtime as rt
from fcs.runtime.executive.clock import MonotonicClock
from fcs.runtime.executive.perf_io import save_perf
from fcs.runtime.executive.schedule import ScheduleError, task_table, validate_schedule
from fcs.runtime.process.files import RUN_UMASK, save_npz, write_json_atomic
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, Log, StopFlag
from fcs.runtime.process.options import apply_realtime_settings, check_task_rates, telemetry_sinks


def load_inputs(opts: FcsOptions) -> tuple[Mission, bytes, tuple | None]:
    """The mission (with --config applied), the key and the checkpoint to resume from (or None)."""
    mission = load_mission(opts.scenario, opts.duration)
    if opts.config:
        try:
            mission = replace(mission, fcs=load_config(read_toml(opts.config), mission.fcs))
        except ConfigError as exc:
            raise ScenarioError(f"{opts.config}: {exc}") from exc
    check_options_against_mission(opts, mission)
    key = load_key_file(opts.key_file)
    if opts.resume is None:
        return mission, key, None
    try:
        checkpoint = read_checkpoint(opts.resume or Path(opts.run_dir) / "fcs_checkpoint.bin")
    except CheckpointError as exc:
        raise StartupError(f"--resume: {exc}") from exc
    meta = checkpoint[1]
    if meta.get("mission") != mission.name or meta.get("estimator") != mission.fcs.estimator:
        raise StartupError(f"--resume: the checkpoint is of mission {meta.get('mission')!r} with estimator "
                           f"{meta.get('estimator')!r}, not {mission.name!r} with {mission.fcs.estimator!r}")
    return mission, key, checkpoint


def check_options_against_mission(opts: FcsOptions, mission: Mission) -> None:
    """What the options must satisfy for this mission (StartupError naming the option); `hsv run` calls
    it too, before either process starts."""
    rate_hz = int(round(1.0 / mission.dt_s))
    check_task_rates(rate_hz, {"--telemetry-rate": opts.telemetry_rate})
    est_rate = 1.0 / (ukf_correction_period_steps(mission.fcs) * mission.dt_s) if mission.fcs.estimator == "ukf" else 0.0
    values = {"estimator_rate_hz": est_rate, "telemetry_rate_hz": opts.telemetry_rate,
              "control_budget_us": opts.control_budget_us, "estimator_budget_us": opts.estimator_budget_us}
    features = {"link", "checkpoint", "telemetry"} | ({"estimator"} if est_rate else set())
    try:  # the same table FcsNode builds, with every optional task in it
        validate_schedule(rate_hz, task_table(FCS_TASKS, rate_hz, values, features))
    except ScheduleError as exc:
        raise StartupError(f"--control-budget-us / --estimator-budget-us: {exc}") from None


def build_node(mission: Mission, opts: FcsOptions, key: bytes, log, telemetry) -> tuple[FcsNode, PlantLink]:
    """The link and the node the options ask for (telemetry: (sinks, recording id) or None)."""
    link = PlantLink(key, opts.port, opts.plant_port, lockstep=opts.mode == "lockstep")
    link.parameters = parameter_list(mission.fcs)
    factory = None
    if telemetry is not None:
        from fcs.app.telemetry import FcsTelemetry  # loads rerun's blueprint API: only when telemetry is on
        sinks, rid = telemetry
        factory = lambda n: FcsTelemetry(n, sinks, rid, opts.telemetry_rate, not opts.no_blueprint,  # noqa: E731
                                         f"{mission.name} ({opts.mode})")
    ckpt = CheckpointWriter(opts.checkpoint_path) if opts.checkpoint_path else None
    features = ("link", "checkpoint") if ckpt is not None else ("link",)
    node = FcsNode(mission, link, MonotonicClock(), features=features, realtime=opts.mode == "realtime",
                   budgets={"control_budget_us": opts.control_budget_us,
                            "estimator_budget_us": opts.estimator_budget_us},
                   sensor_timeout_ms=opts.sensor_timeout_ms, telemetry_rate_hz=opts.telemetry_rate,
                   telemetry_factory=factory, checkpoint=ckpt, log=log)
    return node, link


def main(argv: list[str] | None = None) -> int:
    log = Log("fcs")
    stop = StopFlag().install()
    try:
        opts = parse_options(argv, __doc__)
        mission, key, checkpoint = load_inputs(opts)
        run_dir = Path(opts.run_dir)
        telemetry = telemetry_sinks(opts, run_dir, "fcs.rrd" if opts.resume is None else "fcs-resumed.rrd")
        if not telemetry[0].enabled:
            telemetry = None
        replay = load_replay_state(opts.key_file, FCS_SYSTEM_ID, FCS_COMPONENT_ID)
    except (ScenarioError, KeyFileError, StartupError, ReplayStateError) as exc:
        print(f"fcs: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    os.umask(RUN_UMASK)
    run_dir.mkdir(parents=True, exist_ok=True)
    try:
        node, link = build_node(mission, opts, key, log, telemetry)
    except (OSError, ScheduleError) as exc:
        print(f"fcs: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    link.replay = ReplayKeeper(replay, link.rx.verifier, link.enc.clock)
    log(f"replay state {replay.path.name}: {'loaded' if replay.found else 'none yet (first use of this key)'}; "
        f"frames signed before now are refused")
    log(f"mission {mission.name}: estimator {mission.fcs.estimator}, {mission.n_steps} steps at "
        f"{node.rate_hz} Hz, mode {opts.mode}, plant 127.0.0.1:{opts.plant_port}, own port {link.ep.port}")
    if checkpoint is not None:
        node.resume(*checkpoint)
        log(f"resumed from the checkpoint of step {node.resumed_from_step}")
    if opts.ready_file:
        write_json_atomic(opts.ready_file, {"port": link.ep.port, "pid": os.getpid()})
    log("task table: " + ", ".join(f"{t.name} {t.rate_hz:g} Hz budget {t.budget_us:g} us" for t in node.tasks))
    return _fly(node, link, opts, stop, log)


def _fly(node: FcsNode, link: PlantLink, opts: FcsOptions, stop: StopFlag, log) -> int:
    """Run the loop the options ask for; write the history, perf and summary whatever happens."""
    prio = apply_realtime_settings(opts, log)
    if node.tlm is not None:
        node.tlm.start()
        for problem in node.tlm.rec.problems:
            log(f"telemetry: {problem}")
    pacer = Pacer(node.exec.period_ns, opts.phase_us, link.sample) if opts.mode == "realtime" else None
    code, reason = EXIT_OK, "done"
    try:
        with rt.LoopGc():
            if pacer is None:
                run_lockstep(node, link, stop.event, opts)
            else:
                run_realtime(node, link, stop.event, opts, pacer)
    except PlantSilent as exc:
        log(f"error: {exc}")
        code, reason = EXIT_FAILED, "plant silent"
    finally:
        if stop.signal_name:
            reason = f"stopped by {stop.signal_name}"
        if prio is not None:
            rt.restore_priority(prio)
        if node.ckpt is not None:
            node.ckpt.close()
        if node.tlm is not None:
            for problem in node.tlm.close().get("problems", []):
                log(f"telemetry: {problem}")
        link.ep.drain_at_close()   # counted, so every datagram that reached the socket is in the summary
        link.replay.close()        # the newest timestamps, for the next process with this key
        summary = {"mode": opts.mode, **node.summary(), **link.summary(),
                   **(pacer.summary() if pacer is not None else {}), "exit_reason": reason}
        link.close()
        suffix = "" if opts.resume is None else "_resumed"
        run_dir = Path(opts.run_dir)
        save_npz(run_dir / f"fcs_history{suffix}.npz", node.rec.result())
        save_perf(run_dir / f"fcs_perf{suffix}.npz", node.exec.perf, node.tasks)
        write_json_atomic(run_dir / f"fcs_summary{suffix}.json", summary)
    ex = summary["executive"]
    log(f"{reason}: last step {summary['last_step']}, {ex['cycles_run']} cycles, overruns {ex['overruns']}, "
        f"slips {ex['slips']}, late samples {ex['late_samples']}, duplicates answered "
        f"{summary['duplicates_answered']}, safe-mode entries {summary['safe_mode_entries']}, "
        f"link rejects {summary['link_rejects']}")
    return code


if __name__ == "__main__":
    sys.exit(main())
