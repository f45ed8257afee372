"""`hsv timing`: a HIL-style timing test of both processes in real time.

Measures the machine's floor first (a bare spin loop at the same rate, no work), then runs the
scenario with both processes in real-time mode and writes timing.json and timing.png into the run
folder: achieved rate, period error, compute time per task, sensor-to-actuator latency, overruns,
slips, late commands, and the executive's jitter as a ratio to the floor.
"""
from __future__ import annotations

from fcs.runtime.executive.floor import measure_spin_floor
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT
from sim_bridge.tools.cli.run_cmd import add_passthrough_arguments, load_checked
from sim_bridge.tools.cli.rundir import new_run_dir
from sim_bridge.tools.cli.telemetry_args import add_telemetry_arguments
from sim_bridge.tools.cli.two_process import run_two_process
from sim_bridge.tools.scenario import write_resolved_scenario

HELP = "Real-time timing test of both processes (timing.json, timing.png, a one-screen table)."


def add_arguments(p) -> None:
    p.add_argument("--scenario", default="fig2", help="scenario to fly (default fig2)")
    p.add_argument("--duration", type=float, default=60.0, help="seconds of real time (default 60)")
    p.add_argument("--rate", type=int, default=1000, help="loop rate of both processes [Hz] (default 1000)")
    p.add_argument("--floor-seconds", type=float, default=5.0,
                   help="length of the bare spin-loop floor measurement [s] (default 5)")
    p.add_argument("--rt-priority", action="store_true",
                   help="ask for SCHED_FIFO in both processes (needs privileges; the logs say whether it worked)")
    p.add_argument("--pin", action="store_true", help="pin the plant to CPU 0 and the fcs to CPU 1")
    p.add_argument("--spin-margin-us", type=float, default=1000.0,
                   help="the flight computer's spin margin, also used for the floor's bare loop (default 1000: "
                        "spin the whole period; e.g. 300 sleeps most of it)")
    p.add_argument("--out", help="run folder (default: a new folder under logs/)")
    add_telemetry_arguments(p)
    add_passthrough_arguments(p)


def main(args) -> int:
    if args.rate <= 0 or 1_000_000 % args.rate:
        print(f"hsv: error: --rate {args.rate} must divide 1 MHz (a whole number of microseconds per step)")
        return EXIT_BAD_INPUT
    args.mode = "realtime"
    args.no_plots = False
    args.faults = None
    sc = load_checked(args)
    if sc is None:
        return EXIT_BAD_INPUT
    run_dir = new_run_dir(f"timing-{sc.name}", args.out)
    write_resolved_scenario(args.scenario, run_dir / "scenario.toml", duration_s=args.duration,
                            dt_s=1.0 / args.rate)
    print(f"measuring the machine's floor: a bare spin loop at {args.rate} Hz for {args.floor_seconds:g} s ...")
    args.floor = measure_spin_floor(args.rate, args.floor_seconds, spin_margin_us=int(args.spin_margin_us))
    extra = []
    if args.rt_priority:
        extra.append("--rt-priority")
    args.fcs_args = (extra + (["--pin-cpu", "1"] if args.pin else []) + [f"--spin-margin-us={args.spin_margin_us:g}"]
                     + args.fcs_args)
    args.plant_args = extra + (["--pin-cpu", "0"] if args.pin else []) + args.plant_args
    print(f"running {sc.name} in real time for {args.duration:g} s at {args.rate} Hz ...")
    return run_two_process(sc, args, run_dir)
