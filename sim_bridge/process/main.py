"""`sim-bridge`: the plant-simulator process (the vehicle hardware stand-in of the HIL link).

Listens on a UDP port on 127.0.0.1, waits for the flight computer to speak first (a signed
HEARTBEAT), then publishes HSV_SENSOR at the sensor rate and applies HSV_ACTUATOR commands.
Writes plant_history.npz, plant_summary.json and the run's .tlog into --run-dir; logs to stdout.
With --gcs-port it is also a vehicle for a ground station (MAVProxy, QGroundControl) on its own
socket: unsigned by default (--gcs-signing), read-only parameters, every command refused, all
traffic of that port in gcs.tlog (sim_bridge/process/gcs_port.py).
Exit codes: 0 done or stopped by SIGINT/SIGTERM, 1 link failure, 2 bad input, 3 vehicle diverged.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

from fcs.link.key_file import KeyFileError, load_key_file  # noqa: E402
from fcs.process.process_args import (StartupError, add_common_arguments, apply_realtime_settings,  # noqa: E402
                                      check_positive, telemetry_sinks)
from sim_bridge.process.gcs_options import add_gcs_arguments, check_gcs_arguments  # noqa: E402
from fcs.process.lifecycle import (EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_FAILED, EXIT_OK, Log,  # noqa: E402
                                   StopFlag, write_json_atomic)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sim-bridge", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True,
                   help="built-in scenario name (fig2..fig7) or scenario TOML path: plant preset, initial "
                        "offsets, sensors, duration, time step")
    add_common_arguments(p, peer="fcs", rrd_name="plant.rrd")
    p.add_argument("--port", type=int, default=14600, help="UDP port to listen on, 127.0.0.1 (0: any free port)")
    p.add_argument("--no-tlog", action="store_true", help="do not write traffic.tlog")
    add_gcs_arguments(p)
    p.add_argument("--connect-timeout-s", type=float, default=30.0,
                   help="give up if the flight computer has not spoken within this time (default 30)")
    p.add_argument("--resend-ms", type=float, default=5.0,
                   help="lockstep: resend the sample when its command has not come within this time (default 5)")
    p.add_argument("--lockstep-timeout-s", type=float, default=10.0,
                   help="lockstep: give up when one step has waited this long (default 10)")
    p.add_argument("--failsafe-timeout-ms", type=float, default=50.0,
                   help="realtime: hold the last command after this long without a valid one (default 50)")
    p.add_argument("--failsafe-grace-ms", type=float, default=200.0,
                   help="realtime: then command trim throttle and elevator after this further time (default 200)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    log = Log("plant")
    stop = StopFlag().install()
    from sim_bridge.scenario import ScenarioError, load_scenario
    try:
        sc = load_scenario(args.scenario, duration_s=args.duration)
        key = load_key_file(args.key_file)
    except (ScenarioError, KeyFileError) as exc:
        print(f"sim-bridge: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    run_dir = Path(args.run_dir)
    try:
        check_positive(args, ("resend_ms", "lockstep_timeout_s", "failsafe_timeout_ms", "connect_timeout_s"))
        sinks, rid = telemetry_sinks(args, run_dir, "plant.rrd")
        check_gcs_arguments(args, key)
    except StartupError as exc:
        print(f"sim-bridge: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    run_dir.mkdir(parents=True, exist_ok=True)
    args.tlog = None if args.no_tlog else str(run_dir / "traffic.tlog")
    args.spin_wait_s = max(0.0, args.spin_wait_us) / 1e6
    from fcs.executive.perf_io import save_histogram
    from sim_bridge.history import save_history
    from sim_bridge.process.plant_app import LinkGaveUp, PlantApp
    factory = None
    if sinks.enabled:
        from sim_bridge.process.plant_telemetry import PlantTelemetry
        factory = lambda a: PlantTelemetry(a, sinks, rid, args.telemetry_rate)  # noqa: E731
    try:
        app = PlantApp(sc, args, key, log, stop.event, factory)
    except OSError as exc:
        print(f"sim-bridge: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    log(f"scenario {sc.name} ({sc.plant_preset}, {sc.sensor_suite} sensors {sc.sensor_preset}), "
        f"mode {args.mode}, {sc.n_steps} steps of {sc.dt_s * 1e3:g} ms, listening on 127.0.0.1:{app.ep.port}")
    if app.gcs_port is not None:
        log(f"ground-station port 127.0.0.1:{app.gcs_port.port} -> 127.0.0.1:{args.gcs_port} "
            f"(signing {args.gcs_signing})")
    apply_realtime_settings(args, log)
    if app.tlm is not None:
        app.tlm.start()
        for problem in app.tlm.rec.problems:
            log(f"telemetry: {problem}")
    if args.ready_file:  # after telemetry: a gRPC server (--telemetry serve) is up by now
        write_json_atomic(args.ready_file, {"port": app.ep.port, "pid": os.getpid()})
    code = EXIT_OK
    try:
        if args.mode == "lockstep":
            app.run_lockstep()
        else:
            app.run_realtime()
    except LinkGaveUp as exc:
        log(f"error: {exc}")
        code = EXIT_FAILED
    finally:
        if app.tlm is not None:
            for problem in app.tlm.close().get("problems", []):
                log(f"telemetry: {problem}")
        summary = app.summary()
        summary["exit_reason"] = (f"stopped by {stop.signal_name}" if stop.signal_name else
                                  "link gave up" if code == EXIT_FAILED else "done")
        app.close()
        save_history(run_dir / "plant_history.npz", app.hist.result())
        save_histogram(run_dir / "plant_latency.npz", app.latency)
        write_json_atomic(run_dir / "plant_summary.json", summary)
    if summary["diverged"]:
        code = EXIT_DIVERGED
    lat = summary["latency_us"]
    log(f"{summary['exit_reason']}: {summary['steps']} steps, {summary['x_realtime']}x real time, "
        f"resends {summary['resends']}, late commands {summary['late_commands']}, latency p50/p99 "
        f"{lat.get('p50')}/{lat.get('p99')} us, rejects {summary['rejects']}")
    return code


if __name__ == "__main__":
    sys.exit(main())
