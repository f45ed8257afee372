"""`hsv run --mode lockstep|realtime`: both processes over MAVLink UDP, one run folder.

Starts the plant (`python -m sim_bridge.app.main`), waits until it listens, optionally puts
the seeded UDP fault proxy in between, starts the flight computer (`python -m fcs.app.main`),
waits for both and stops both cleanly (also on Ctrl-C / SIGTERM: the children get SIGTERM, flush
and exit). Then it joins their outputs into the run folder: history.npz (plant truth + commands
and the flight computer's internals on one step index), metrics.json, plots, timing.json (real
time), run.rrd, the .tlog and each process's log; each process's own history and recording are then
removed once the merge is verified (sim_bridge/tools/cli/run_parts.py; --keep-parts keeps them).

`check_process_options` parses both processes' command lines exactly as they will be given, with the
processes' own parsers and checks (fcs.app.options, sim_bridge.app.options and their checks against
the scenario), so `hsv run` refuses a bad option (exit 2, the option named) before it creates the
run folder, the key or either process.
"""
from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from fcs.app.main import check_options_against_mission
from fcs.app.options import parse_options as parse_fcs_options
from fcs.icd.key_file import generate_key_file
from fcs.runtime.executive.rt_policy import plan_cpus
from fcs.runtime.process.child import ChildProcess
from fcs.runtime.process.lifecycle import EXIT_FAILED
from fcs.runtime.process.options import StartupError, telemetry_sinks
from sim_bridge.app.gcs.options import gcs_key
from sim_bridge.app.main import check_options_against_scenario
from sim_bridge.app.options import parse_options as parse_plant_options
from sim_bridge.tools.cli import remote_fcs
from sim_bridge.tools.cli.run_results import collect_results
from sim_bridge.tools.cli.rundir import write_json
from sim_bridge.tools.cli.standby_pair import plant_args as standby_plant_args
from sim_bridge.tools.cli.standby_pair import start_standby
from sim_bridge.tools.cli.telemetry_args import process_telemetry_args, recording_id
from sim_bridge.tools.faults.process_launcher import FaultProxyProcess

# The fault proxy stands for the network between the processes: SCHED_FIFO like the loops (if allowed),
# so that another process's CPU does not hold the link up (a starved proxy delayed a healthy lane's
# commands by 50 ms with one core busy, and the plant took it for a dead lane).
PROXY_RT_PRIORITY = 50


def process_arguments(args, run_dir: Path, plant_port: int = 1) -> tuple[list[str], list[str]]:
    """(plant's, fcs's) options as `hsv run` passes them, the user's --plant-arg / --fcs-arg last (so
    they can override); the telemetry options are made once and kept in args (recording id)."""
    if getattr(args, "_tlm_args", None) is None:
        args._tlm_args = process_telemetry_args(args)
        args.recording_id = recording_id(args._tlm_args[0])
    tlm_plant, tlm_fcs = args._tlm_args
    path = str((run_dir / "scenario.toml").resolve())  # written by `hsv run` with the overrides applied
    common = ["--scenario", path, "--mode", args.mode, "--key-file", str(run_dir / "link.key"),
              "--run-dir", str(run_dir)]
    pins = {}
    if args.mode == "realtime" and not getattr(args, "remote_fcs", False):   # each loop on a CPU of its own where there are enough (rt_policy.plan_cpus)
        args._cpu_plan = plan_cpus(("fcs", "plant", "standby") if getattr(args, "standby", False) else ("fcs", "plant"))
        pins = {k: ["--pin-cpu", str(c)] for k, c in args._cpu_plan.items() if c is not None}
    listen = remote_fcs.plant_listen_arguments(args) if getattr(args, "remote_fcs", False) else ["--port", "0"]
    plant = [*common, *tlm_plant, *standby_plant_args(args), *listen, "--ready-file", str(run_dir / "plant.ready"),
             *pins.get("plant", [])]
    if getattr(args, "remote_fcs", False):    # the board's command line (its own paths), checked as given
        bind = remote_fcs.bind_address(args)
        plant_at = f"{bind.host}:{plant_port if plant_port > 1 else bind.port or 14600}"
        return ([*plant, *(getattr(args, "plant_args", []) or [])],
                remote_fcs.fcs_command(args, run_dir, tlm_fcs, plant_at)[1:])
    fcs = [*common, *tlm_fcs, "--plant-port", str(plant_port), "--ready-file", str(run_dir / "fcs.ready"),
           *pins.get("fcs", [])]
    return ([*plant, *(getattr(args, "plant_args", []) or [])], [*fcs, *(getattr(args, "fcs_args", []) or [])])


def check_process_options(sc, args, run_dir: Path) -> str | None:
    """None if both processes will accept the options `hsv run` gives them, else the message (naming
    the option). Reads and writes nothing but a --gcs-key-file given to the plant."""
    plant_argv, fcs_argv = process_arguments(args, run_dir)
    side = "sim-bridge"
    try:
        plant = parse_plant_options(plant_argv)
        check_options_against_scenario(plant, sc.plant_side)
        gcs_key(plant, b"")
        side = "fcs"
        fcs = parse_fcs_options(fcs_argv, here=not getattr(args, "remote_fcs", False))
        check_options_against_mission(fcs, sc.mission)
        telemetry_sinks(fcs, run_dir, "fcs.rrd")
    except StartupError as exc:
        return f"{side} option: {exc}"
    except SystemExit:  # argparse has printed the process's usage and the bad option
        return f"{side}: the options above are refused (passed with --{'plant' if side != 'fcs' else 'fcs'}-arg?)"
    return None


def run_two_process(sc, args, run_dir: Path) -> int:
    key_path = run_dir / "link.key"
    generate_key_file(key_path)  # the run folder is new: O_EXCL, never an existing file
    plant_argv, _ = process_arguments(args, run_dir)
    common = plant_argv[:plant_argv.index("--run-dir") + 2]   # scenario, mode, key, run folder (lane B's too)
    ready = run_dir / "plant.ready"
    requested_stop = {"signal": None}

    def on_signal(signum, _frame):
        requested_stop["signal"] = signal.Signals(signum).name

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    plant = fcs = proxy = fcs_b = None
    xch, extra_fcs = {}, []
    t0 = time.monotonic()
    try:
        plant = ChildProcess("plant", [sys.executable, "-m", "sim_bridge.app.main", *plant_argv],
                             run_dir / "plant.log")
        info = plant.wait_ready_file(ready, timeout_s=60.0, stop=lambda: requested_stop["signal"])
        if info is None:
            print(f"hsv: error: the plant did not start (see {run_dir / 'plant.log'})", file=sys.stderr)
            return EXIT_FAILED
        port = info["port"]
        if getattr(args, "standby", False):    # lane B first: the primary is told its cross-channel port
            fcs_b, xch_port = start_standby(args, common, port, run_dir, lambda: requested_stop["signal"])
            if xch_port is None:
                return EXIT_FAILED
            xch = {"fcs_b": fcs_b.pid, "fcs_b_xch_port": xch_port}
            extra_fcs = extra_fcs + ["--cross-channel-port", str(xch_port)]
        remote = getattr(args, "remote_fcs", False)
        if getattr(args, "faults", None):
            listen = remote_fcs.bind_address(args) if remote else None
            proxy = FaultProxyProcess(args.faults, port, work_dir=run_dir, extra_args=("--rt-priority", str(PROXY_RT_PRIORITY)),
                                      **({"listen_host": listen.host, "listen_port": listen.port} if listen else {}))
            proxy.start()
            port = proxy.listen_port
        if remote:     # the flight computer is started by hand on the board
            listening = f"{remote_fcs.bind_address(args).host}:{port}"
            remote_fcs.announce(args, run_dir, [".venv/bin/fcs", *process_arguments(args, run_dir, port)[1]],
                                listening)
            write_json(run_dir / "pids.json", {"plant": plant.pid, "fcs": None, "plant_port": info["port"],
                                               "proxy_port": port if proxy is not None else None,
                                               "listening": listening})
        else:
            fcs_argv = process_arguments(args, run_dir, port)[1] + extra_fcs
            fcs = ChildProcess("fcs", [sys.executable, "-m", "fcs.app.main", *fcs_argv], run_dir / "fcs.log")
            write_json(run_dir / "pids.json", {"plant": plant.pid, "fcs": fcs.pid, "plant_port": info["port"],
                                               "proxy_port": port if proxy is not None else None, **xch})
        _wait_pair(plant, [c for c in (fcs, fcs_b) if c is not None], lambda: requested_stop["signal"])
    finally:
        for child in (fcs, fcs_b, plant):
            if child is not None:
                child.stop()
        proxy_stats = proxy.stop() if proxy is not None else None
        for s, h in old.items():
            signal.signal(s, h)
    wall_s = time.monotonic() - t0
    remote_fcs.write_run_record(args, run_dir, {"plant_exit_code": plant.returncode, "wall_s": round(wall_s, 3),
                                                "stopped_by": requested_stop["signal"]})
    code = collect_results(sc, args, run_dir, plant.returncode, fcs.returncode if fcs else None,
                           requested_stop["signal"], wall_s, proxy_stats,
                           drop_parts=not (getattr(args, "keep_parts", False) or getattr(args, "remote_fcs", False)))
    if getattr(args, "remote_fcs", False):
        return remote_fcs.after_run(run_dir, code)
    return code


def _wait_pair(plant, lanes, stop) -> None:
    """Until all have exited, or stop() says so.

    The plant is the vehicle: if the flight computer dies, the plant flies on (on the standby, or in
    its failsafe) until its run ends (real time) or it gives up waiting (lockstep), so that
    `fcs --resume` can take over. Only a flight computer that refused its input (exit 2) stops the
    run at once. When the plant ends, the flight computers get a grace period to see the end of the
    run, then they are stopped.
    """
    grace_deadline = None
    while True:
        if stop():
            return
        p_done = plant.poll() is not None
        f_done = [f.poll() is not None for f in lanes]
        if p_done and all(f_done):
            return
        if any(d and f.returncode == 2 for d, f in zip(f_done, lanes)):
            return
        if p_done and grace_deadline is None:
            grace_deadline = time.monotonic() + 5.0
        if grace_deadline is not None and time.monotonic() > grace_deadline:
            return
        time.sleep(0.05)
