"""`fcs`: the flight-computer process (observer + PI + DSC at a fixed rate on the executive).

Reads its mission from a scenario TOML (only name, duration_s, dt_s, [commands] and [fcs]; it knows
nothing of the plant), speaks first to the plant at --plant (127.0.0.1:14600 by default) with a signed HEARTBEAT,
then closes the loop over MAVLink 2. Writes fcs_history.npz, fcs_summary.json and fcs_perf.npz into
--run-dir (mode 0640; the checkpoint 0600), and keeps its replay state beside the key file
(KEY.replay-1-1.json, fcs.icd.replay_state); logs to stdout. Every input is checked before anything is
created. Exit codes: 0 done or stopped by SIGINT/SIGTERM, 1 link failure, 2 bad input.
"""
from __future__ import annotations

import time

T_MODULE_NS = time.monotonic_ns()  # before any other import: start-up is measured from here (fcs.app.startup)

import os  # noqa: E402
import sys  # noqa: E402
from dataclasses import replace
from pathlib import Path

from fcs.app.checkpoint import CheckpointError, CheckpointWriter, read_checkpoint
from fcs.app.loops import PlantSilent, run_lockstep, run_realtime
from fcs.app.node import FCS_TASKS, FcsNode
from fcs.app.options import FcsOptions, StartupError, parse_options
from fcs.app.pacer import SamplePacer
from fcs.app.parameters import parameter_list
from fcs.app.plant_link import PlantLink
from fcs.app.startup import StartupMarks
from fcs.icd.codec import FCS_COMPONENT_ID, LANE_SYSTEM_IDS
from fcs.icd.key_file import KeyFileError, key_id, load_key_file
from fcs.icd.replay_state import ReplayKeeper, ReplayStateError, load_replay_state
from fcs.law.config import ConfigError, load_config, ukf_correction_period_steps
from fcs.law.mission import Mission, load_mission
from fcs.law.values import ScenarioError, read_toml
from fcs.law.warm_up import prepare_law
from fcs.runtime.executive import realtime as rt
from fcs.runtime.executive.steal import StealMeter, format_steal
from fcs.runtime.executive.clock import MonotonicClock, monotonic_ns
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


def build_lane(opts: FcsOptions, key: bytes, link: PlantLink, log):
    """The standby machinery (fcs.app.standby) if this process is one lane of a redundant pair, else None."""
    if not opts.in_pair:
        return None
    from fcs.app.cross_channel import CrossChannelLink
    from fcs.app.standby import Lane
    ccdl = None
    if opts.xch_rate_hz > 0:
        xch = opts.cross_channel_address
        ccdl = CrossChannelLink(key, opts.lane, link.enc.clock, link.d, opts.cross_channel_bind_address.pair(),
                                xch.pair() if xch is not None else None)
    return Lane(opts.lane, ccdl, realtime=opts.mode == "realtime", xch_rate_hz=opts.xch_rate_hz, log=log,
                standby_spin_margin_us=opts.standby_spin_margin_us)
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
    link = PlantLink(key, opts.bind_address.pair(), opts.plant_address.pair(), lockstep=opts.mode == "lockstep",
                     lane=opts.lane)
    link.parameters = parameter_list(mission.fcs)
    factory = None
    if telemetry is not None:
        sinks, rid = telemetry
        blueprint = not opts.no_blueprint and opts.resume is None and not opts.standby  # the first primary sends it

        def factory(n):
            from fcs.app.telemetry import FcsTelemetry  # loads rerun's blueprint API: only when telemetry is on
            return FcsTelemetry(n, sinks, rid, opts.telemetry_rate, blueprint,
                                f"{mission.name} ({opts.mode}{', lane B' if opts.standby else ''})")
        if opts.resume is not None:    # a warm restart takes over first, then builds its telemetry
            from fcs.app.deferred_telemetry import DeferredTelemetry
            build = factory
            factory = lambda n: DeferredTelemetry(n, lambda: build(n))  # noqa: E731
    ckpt = CheckpointWriter(opts.checkpoint_path) if opts.checkpoint_path else None
    features = ("link", "checkpoint") if ckpt is not None else ("link",)
    node = FcsNode(mission, link, MonotonicClock(), features=features, realtime=opts.mode == "realtime",
                   budgets={"control_budget_us": opts.control_budget_us,
                            "estimator_budget_us": opts.estimator_budget_us},
                   sensor_timeout_ms=opts.sensor_timeout_ms, telemetry_rate_hz=opts.telemetry_rate,
                   telemetry_factory=factory, checkpoint=ckpt, log=log, lane=build_lane(opts, key, link, log))
    return node, link


def main(argv: list[str] | None = None) -> int:
    marks = StartupMarks(T_MODULE_NS)
    marks.mark("imported")
    log = Log("fcs")
    stop = StopFlag().install()
    try:
        opts = parse_options(argv, __doc__)
        mission, key, checkpoint = load_inputs(opts)
        marks.mark("inputs")
        run_dir = Path(opts.run_dir)
        rrd = f"fcs{'-b' if opts.standby else ''}{'' if opts.resume is None else '-resumed'}.rrd"
        telemetry = telemetry_sinks(opts, run_dir, rrd)
        if not telemetry[0].enabled:
            telemetry = None
        replay = load_replay_state(opts.key_file, LANE_SYSTEM_IDS[opts.lane], FCS_COMPONENT_ID)  # per lane
    except (ScenarioError, KeyFileError, StartupError, ReplayStateError) as exc:
        print(f"fcs: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for line in prepare_law(mission.fcs, mission.schedule):   # kernels loaded, first cycles' paths warmed
        log(line)
    marks.mark("kernels")
    os.umask(RUN_UMASK)
    run_dir.mkdir(parents=True, exist_ok=True)
    try:
        node, link = build_node(mission, opts, key, log, telemetry)
    except (OSError, ScheduleError) as exc:
        print(f"fcs: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    marks.mark("node")
    ccdl = node.lane.ccdl if node.lane is not None else None
    link.replay = ReplayKeeper(replay, link.rx.verifier, link.enc.clock)
    log(f"signing key {opts.key_file} (key id {key_id(key)}); replay state {replay.path.name}: "
        f"{'loaded' if replay.found else 'none yet (first use of this key)'}; frames signed before now are refused")
    log(f"mission {mission.name}: estimator {mission.fcs.estimator}, {mission.n_steps} steps at "
        f"{node.rate_hz} Hz, mode {opts.mode}, plant {opts.plant}, own address {link.ep.address[0]}:{link.ep.port}"
        + (f", lane {'AB'[opts.lane]} (system {link.enc.frame.system_id})" if opts.in_pair else "")
        + (f", cross-channel {ccdl.ep.address[0]}:{ccdl.port}" if ccdl is not None else ""))
    if checkpoint is not None:
        node.resume(*checkpoint)
        log(f"resumed from the checkpoint of step {node.resumed_from_step}")
    if opts.ready_file:
        write_json_atomic(opts.ready_file, {"port": link.ep.port, "pid": os.getpid(),
                                            **({"xch_port": ccdl.port} if ccdl is not None else {})})
    marks.mark("ready")
    log("task table: " + ", ".join(f"{t.name} {t.rate_hz:g} Hz budget {t.budget_us:g} us" for t in node.tasks))
    return _fly(node, link, opts, stop, log, marks)


def _start_telemetry(node: FcsNode, link: PlantLink, opts: FcsOptions, stop: StopFlag, log):
    """Start the telemetry. A warm restart does it in a helper thread (a join function is returned) once it has
    taken over (its first command sent, or half a second of samples as a standby): building it and the
    drain process's start-up (rerun's import: about a second) are off the takeover's path
    (fcs.app.deferred_telemetry). Meanwhile the GIL's switch interval is 0.5 ms, not 5, so the helper
    thread's Python work delays the control loop by at most that much at a time."""
    def start() -> None:
        node.tlm.start()
        for problem in node.tlm.rec.problems:
            log(f"telemetry: {problem}")

    if opts.resume is None:
        start()
        return None

    import threading
    give_up = threading.Event()     # the run ended before it took over

    def start_after_takeover() -> None:
        while not (link.first_command_ns or (link.first_sample_ns and
                                             monotonic_ns() - link.first_sample_ns > 500_000_000)):
            if give_up.wait(0.005) or stop.event.is_set():
                return
        old = sys.getswitchinterval()
        sys.setswitchinterval(0.0005)
        try:
            start()
        finally:
            sys.setswitchinterval(old)
        log(f"telemetry recording from step {node.tlm.deferred_until_step} (taken over first)")

    t = threading.Thread(target=start_after_takeover, name="telemetry-start", daemon=True)
    t.start()
    return lambda: (give_up.set(), t.join(30.0))


def _addresses(opts: FcsOptions, link: PlantLink, node: FcsNode) -> dict:
    """Where this process listened and whom it spoke to (the summary's record of the network)."""
    out = {"own": f"{link.ep.address[0]}:{link.ep.port}", "plant": opts.plant}
    ccdl = node.lane.ccdl if node.lane is not None else None
    if ccdl is not None:
        out["cross_channel_own"] = f"{ccdl.ep.address[0]}:{ccdl.port}"
        out["cross_channel_peer"] = f"{ccdl.ep.peer[0]}:{ccdl.ep.peer[1]}" if ccdl.ep.peer else None
    return out


def _fly(node: FcsNode, link: PlantLink, opts: FcsOptions, stop: StopFlag, log, marks: StartupMarks) -> int:
    """Run the loop the options ask for; write the history, perf and summary whatever happens."""
    rt_status = apply_realtime_settings(opts, log)
    steal = StealMeter().start()
    tlm_start = _start_telemetry(node, link, opts, stop, log) if node.tlm is not None else None
    pacer = (SamplePacer(node.exec.period_ns, opts.phase_us, link, node.exec.perf, node.phases,
                         int(opts.spin_margin_us * 1000)) if opts.mode == "realtime" else None)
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
        if node.ckpt is not None:
            node.ckpt.close()
        if node.tlm is not None:
            if tlm_start is not None:
                tlm_start()     # wait for the deferred start (or call it off)
            for problem in node.tlm.close().get("problems", []):
                log(f"telemetry: {problem}")
        if link.first_sample_ns:
            marks.mark("first_sample", link.first_sample_ns)
        if link.first_command_ns:
            marks.mark("first_command", link.first_command_ns)
        link.ep.drain_at_close()   # counted, so every datagram that reached the socket is in the summary
        link.replay.close()        # the newest timestamps, for the next process with this key
        summary = {"mode": opts.mode, "key_id": key_id(link.key), "addresses": _addresses(opts, link, node),
                   **node.summary(), **link.summary(),
                   **(pacer.summary() if pacer is not None else {}), "startup": marks.summary(),
                   "realtime_policy": rt_status.summary() if rt_status is not None else None,
                   "host_steal": steal.stop(), "exit_reason": reason}
        link.close()
        if node.lane is not None:
            node.lane.close()
        tag, suffix = opts.file_tag, "" if opts.resume is None else "_resumed"   # fcs[_b]_history[_resumed].npz
        run_dir = Path(opts.run_dir)
        save_npz(run_dir / f"fcs{tag}_history{suffix}.npz", node.rec.result())
        save_perf(run_dir / f"fcs{tag}_perf{suffix}.npz", node.exec.perf, node.tasks)
        write_json_atomic(run_dir / f"fcs{tag}_summary{suffix}.json", summary)
    ex = summary["executive"]
    log(f"{reason}: last step {summary['last_step']}, {ex['cycles_run']} cycles, overruns {ex['overruns']}, "
        f"slips {ex['slips']}, late samples {ex['late_samples']}, duplicates answered "
        f"{summary['duplicates_answered']}, safe-mode entries {summary['safe_mode_entries']}, "
        f"link rejects {summary['link_rejects']}"
        + (f", stale cycles {summary['stale_ticks']}, {format_steal(summary['host_steal'])}" if pacer else ""))
    return code


if __name__ == "__main__":
    sys.exit(main())
