"""`sim-bridge`: the plant-simulator process (the vehicle hardware stand-in of the HIL link).

Listens on --bind (127.0.0.1:14600 by default; any IPv4 address by explicit choice, signed), waits for the flight computer to speak first (a signed
HEARTBEAT), then publishes HSV_SENSOR at the sensor rate and applies HSV_ACTUATOR commands.
Writes plant_history.npz, plant_summary.json (mode 0640) and the run's .tlog (0600) into --run-dir, and
keeps its replay state beside the key file (KEY.replay-2-1.json, fcs.icd.replay_state); logs to stdout.
Every input is checked before anything is created.
With --gcs-port it is also a vehicle for a ground station (MAVProxy, QGroundControl) on its own
socket: unsigned by default (--gcs-signing), read-only parameters (the flight computer's, as it sends
them), every command refused, all traffic of that port in gcs.tlog (sim_bridge/app/gcs/port.py).
Exit codes: 0 done or stopped by SIGINT/SIGTERM, 1 link failure, 2 bad input, 3 vehicle diverged.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from fcs.icd.codec import PLANT_COMPONENT_ID, PLANT_SYSTEM_ID
from fcs.icd.key_file import KeyFileError, key_id, load_key_file
from fcs.icd.replay_state import ReplayKeeper, ReplayStateError, load_replay_state
from fcs.law.records import PLANT_END_OF_RUN
from fcs.law.values import ScenarioError
from fcs.runtime.executive.clock import MonotonicClock
from fcs.runtime.executive.perf_io import save_histogram
from fcs.runtime.executive.steal import StealMeter, format_steal
from fcs.runtime.process.files import RUN_UMASK, UnsafeFileError, write_json_atomic
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_FAILED, EXIT_OK, Log, StopFlag
from fcs.runtime.process.options import apply_realtime_settings, check_task_rates, telemetry_sinks
from sim_bridge.app.failsafe import CommandFailsafe
from sim_bridge.app.fcs_link import FcsLink
from sim_bridge.app.gcs.options import gcs_key, port_from_options
from sim_bridge.app.history import save_history
from sim_bridge.app.lane_links import LaneLinks
from sim_bridge.app.loops import LinkGaveUp, run_lockstep, run_realtime
from sim_bridge.app.node import PlantNode
from sim_bridge.app.options import PlantOptions, StartupError, parse_options
from sim_bridge.plant.scenario import load_plant_scenario


def check_options_against_scenario(opts: PlantOptions, sc) -> None:
    """What the options must satisfy for this scenario (StartupError naming the option); `hsv run` calls
    it too, before either process starts."""
    check_task_rates(int(round(1.0 / sc.dt_s)), {"--telemetry-rate": opts.telemetry_rate,
                                                 "--gcs-rate-hz": opts.gcs_rate_hz if opts.gcs_port else 0})


def build_node(sc, opts: PlantOptions, key: bytes, log, telemetry, ground_key: bytes | None = None) -> PlantNode:
    """The link and the node the options ask for (telemetry: (sinks, recording id) or None)."""
    run_dir = Path(opts.run_dir)
    tlog = None if opts.no_tlog else str(run_dir / "traffic.tlog")
    bind = opts.bind_address.pair()
    if opts.lanes == 2:
        link = LaneLinks(key, bind, tlog, lockstep=opts.mode == "lockstep", switch_ms=opts.lane_switch_ms,
                         alive_ms=opts.lane_alive_ms, steady_ms=opts.lane_steady_ms,
                         window_steps=opts.standby_window_steps, log=log)
    else:
        link = FcsLink(key, bind, tlog, log=log)
    ground = port_from_options(opts, ground_key, link.params, link.d, run_dir,
                               f"{sc.name} {opts.mode}, {sc.duration_s:g} s")
    factory = None
    if telemetry is not None:
        from sim_bridge.app.telemetry import PlantTelemetry  # loads rerun: only when telemetry is on
        sinks, rid = telemetry
        factory = lambda n: PlantTelemetry(n, sinks, rid, opts.telemetry_rate, f"{sc.name} ({opts.mode})")  # noqa: E731
    failsafe = (CommandFailsafe(opts.failsafe_timeout_ms, opts.failsafe_grace_ms)
                if opts.mode == "realtime" else None)
    node = PlantNode(sc, link, MonotonicClock(), features=("link",), failsafe=failsafe,
                     telemetry_rate_hz=opts.telemetry_rate, gcs_rate_hz=opts.gcs_rate_hz,
                     telemetry_factory=factory, ground_port=ground, log=log)
    if opts.lanes == 2 and node.tlm is not None:
        link.events = node.tlm          # lane switch-overs and refusals as telemetry events
    return node


def main(argv: list[str] | None = None) -> int:
    log = Log("plant")
    stop = StopFlag().install()
    try:
        opts = parse_options(argv, __doc__)
        sc = load_plant_scenario(opts.scenario, opts.duration)
        check_options_against_scenario(opts, sc)
        key = load_key_file(opts.key_file)
        ground_key = gcs_key(opts, key)
        telemetry = telemetry_sinks(opts, Path(opts.run_dir), "plant.rrd")
        if not telemetry[0].enabled:
            telemetry = None
        replay = load_replay_state(opts.key_file, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID)
    except (ScenarioError, KeyFileError, StartupError, ReplayStateError) as exc:
        print(f"sim-bridge: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if sc.plant_kernels == "compiled":          # numba and the compiled plant: loaded now, never in the loop
        from sim_bridge.plant.kernels.kset import PLANT
        log(PLANT.load_for_process())
    os.umask(RUN_UMASK)
    Path(opts.run_dir).mkdir(parents=True, exist_ok=True)
    try:
        node = build_node(sc, opts, key, log, telemetry, ground_key)
    except UnsafeFileError as exc:
        print(f"sim-bridge: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"sim-bridge: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    node.link.replay = ReplayKeeper(replay, node.link.rx.verifier, node.link.enc.clock)
    for rx in getattr(node.link, "rxs", ())[1:]:   # lane B (--lanes 2): the same floor, frames signed before now
        rx.verifier.floor_10us = node.link.replay.floor_10us
    log(f"signing key {opts.key_file} (key id {key_id(key)}); replay state {replay.path.name}: "
        f"{'loaded' if replay.found else 'none yet (first use of this key)'}; frames signed before now are refused")
    log(f"scenario {sc.name} ({sc.plant_preset}, {sc.sensor_suite} sensors {sc.sensor_preset}), "
        f"mode {opts.mode}, {sc.n_steps} steps of {sc.dt_s * 1e3:g} ms, listening on {node.link.ep.address[0]}:{node.link.ep.port}")
    if node.ground is not None:
        log(f"ground-station port 127.0.0.1:{node.ground.port} -> 127.0.0.1:{opts.gcs_port} "
            f"(signing {opts.gcs_signing})")
    rt_status = apply_realtime_settings(opts, log)
    if node.tlm is not None:
        node.tlm.start()
        for problem in node.tlm.rec.problems:
            log(f"telemetry: {problem}")
    if opts.ready_file:  # after telemetry: a gRPC server (--telemetry serve) is up by now
        write_json_atomic(opts.ready_file, {"port": node.link.ep.port, "pid": os.getpid()})
    return _fly(node, opts, stop, log, key_id(key), rt_status)


def _fly(node: PlantNode, opts: PlantOptions, stop: StopFlag, log, kid: str, rt_status=None) -> int:
    """Run the loop the options ask for; write the history, latency and summary whatever happens."""
    link = node.link
    code, ticker = EXIT_OK, None
    steal = StealMeter().start()
    node.t_start_ns = node.t_end_ns = 0
    try:
        if opts.mode == "lockstep":
            run_lockstep(node, link, stop.event, opts, log)
        else:
            ticker = run_realtime(node, link, stop.event, opts, log)
        if link.connected:
            node.finish(PLANT_END_OF_RUN)
    except LinkGaveUp as exc:
        log(f"error: {exc}")
        code = EXIT_FAILED
    finally:
        if node.tlm is not None:
            for problem in node.tlm.close().get("problems", []):
                log(f"telemetry: {problem}")
        link.ep.drain_at_close()   # counted, so every datagram that reached the socket is in the summary
        link.replay.close()        # the newest timestamps, for the next process with this key
        summary = {"mode": opts.mode, "key_id": kid, "address": f"{link.ep.address[0]}:{link.ep.port}",
                   "fcs_address": f"{link.ep.peer[0]}:{link.ep.peer[1]}" if link.ep.peer else None,
                   **_timing(node, ticker), **node.summary(), **link.summary(),
                   "realtime_policy": rt_status.summary() if rt_status is not None else None,
                   "host_steal": steal.stop()}
        summary["exit_reason"] = (f"stopped by {stop.signal_name}" if stop.signal_name else
                                  "link gave up" if code == EXIT_FAILED else "done")
        link.close()
        if node.ground is not None:
            node.ground.close()
        run_dir = Path(opts.run_dir)
        save_history(run_dir / "plant_history.npz", node.hist.result())
        save_histogram(run_dir / "plant_latency.npz", link.latency)
        write_json_atomic(run_dir / "plant_summary.json", summary)
    if summary["diverged"]:
        code = EXIT_DIVERGED
    lat = summary["latency_us"]
    log(f"{summary['exit_reason']}: {summary['steps']} steps, {summary['x_realtime']}x real time, "
        f"resends {summary['resends']}, late commands {summary['late_commands']}, latency p50/p99 "
        f"{lat.get('p50')}/{lat.get('p99')} us, rejects {summary['rejects']}"
        + (f", slips {summary.get('slips')}, {format_steal(summary['host_steal'])}" if ticker is not None else ""))
    return code


def _timing(node: PlantNode, ticker) -> dict:
    """Wall time, speed and (real time) the ticker's slips."""
    wall_s = max(1e-9, (node.t_end_ns - node.t_start_ns) / 1e9) if node.t_end_ns else 0.0
    out = {"wall_time_s": round(wall_s, 4),
           "x_realtime": round(node.k * node.dt_s / wall_s, 3) if wall_s else None,
           "achieved_rate_hz": round(node.k / wall_s, 2) if wall_s else None}
    if ticker is not None:
        out["slips"], out["ticks_skipped"] = ticker.slips, ticker.ticks_skipped
    return out


if __name__ == "__main__":
    sys.exit(main())
