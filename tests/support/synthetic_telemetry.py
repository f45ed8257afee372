"""Example schemas for both processes and a synthetic flight that exercises the recorder.

`example_fcs_schema()` / `example_plant_schema()` list the dashboard's entity paths with
labels, colours and units - a starting point for the real schemas. `python
tests/support/synthetic_telemetry.py --rrd out.rrd --role fcs --duration-s 3` records a synthetic run at
1 kHz (sinusoids, a few events); tests use it as a real child process (SIGKILL, merge), and
it feeds the dashboard screenshot.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from fcs.runtime.telemetry.blueprint import build_blueprint
from fcs.runtime.telemetry.events import EV_MODE_CHANGE, EV_OVERRUN, EV_SCENARIO_STEP
from fcs.runtime.telemetry.recorder import TelemetryRecorder
from fcs.runtime.telemetry.schema import TelemetrySchema
from fcs.runtime.telemetry.sink import SinkConfig

_RED, _GREEN, _BLUE = (230, 70, 70), (80, 200, 120), (90, 140, 255)
_ORANGE, _PURPLE, _GREY = (255, 165, 60), (180, 110, 230), (170, 170, 170)


def example_plant_schema() -> TelemetrySchema:
    """What the plant simulator logs: the true vehicle state."""
    return TelemetrySchema.from_tuples([
        ("/vehicle/state/h_ft", "h", _BLUE, "ft"),
        ("/vehicle/state/V_fps", "V", _BLUE, "ft/s"),
        ("/vehicle/state/gamma_deg", "gamma true", _BLUE, "deg"),
        ("/vehicle/state/alpha_deg", "alpha true", _BLUE, "deg"),
        ("/vehicle/state/q_degps", "q true", _BLUE, "deg/s"),
        ("/vehicle/state/theta_deg", "theta", _BLUE, "deg"),
        ("/vehicle/state/beta", "throttle actual", _BLUE, ""),
        ("/vehicle/state/elevator_deg", "elevator actual", _BLUE, "deg"),
        ("/link/tx_rate_hz", "plant tx", _GREEN, "Hz"),
        ("/link/rx_rate_hz", "plant rx", _ORANGE, "Hz"),
    ])


def example_fcs_schema() -> TelemetrySchema:
    """What the flight computer logs: commands, estimates, controller internals, timing."""
    rows = [
        ("/fcs/estimate/h_ft", "h est", _ORANGE, "ft"),
        ("/fcs/estimate/gamma_deg", "gamma est", _ORANGE, "deg"),
        ("/fcs/estimate/alpha_deg", "alpha est", _ORANGE, "deg"),
        ("/fcs/estimate/q_degps", "q est", _ORANGE, "deg/s"),
        ("/fcs/cmd/h_cmd_ft", "h cmd", _RED, "ft"),
        ("/fcs/cmd/h_filtered_ft", "h ref", _GREEN, "ft"),
        ("/fcs/cmd/V_cmd_fps", "V cmd", _RED, "ft/s"),
        ("/fcs/cmd/V_filtered_fps", "V ref", _GREEN, "ft/s"),
        ("/fcs/cmd/gamma_demand_deg", "gamma demand", _RED, "deg"),
        ("/fcs/cmd/elevator_deg", "elevator cmd", _RED, "deg"),
        ("/fcs/cmd/throttle", "throttle cmd", _RED, ""),
        ("/observer_error/gamma_deg", "gamma err", _PURPLE, "deg"),
        ("/observer_error/alpha_deg", "alpha err", _ORANGE, "deg"),
        ("/fcs/timing/period_error_us", "period error", _ORANGE, "us"),
        ("/fcs/timing/compute_us", "compute", _BLUE, "us"),
        ("/fcs/timing/latency_us", "latency", _PURPLE, "us"),
        ("/fcs/timing/overruns", "overruns", _RED, "count"),
        ("/link/resends", "resends", _GREY, "count"),
        ("/link/rejects/crc", "rejects crc", _RED, "count"),
        ("/link/rejects/stale", "rejects stale", _ORANGE, "count"),
    ]
    rows += [(f"/fcs/dsc/{n}", n, c, "") for n, c in
             zip(("S1", "S2", "S3", "z2", "z3"), (_RED, _GREEN, _BLUE, _ORANGE, _PURPLE))]
    rows += [(f"/fcs/nn/{n}", f"|W {n}|", c, "") for n, c in
             zip(("gf1", "g1", "gf3", "g3", "qc", "gammac"),
                 (_RED, _GREEN, _BLUE, _ORANGE, _PURPLE, _GREY))]
    return TelemetrySchema.from_tuples(rows)


def fill_synthetic(row: np.ndarray, t_s: float, phases: np.ndarray) -> None:
    """Plausible-looking values: channel k is a slow sinusoid with its own phase (no alloc)."""
    np.multiply(phases, 1.0 + 0.1 * t_s, out=row)
    np.sin(row, out=row)
    row *= 1.0 + 0.2 * math.sin(0.5 * t_s)


def run_synthetic(rrd_path: str, role: str, duration_s: float, *, app_id: str,
                  recording_id: str, loop_rate_hz: float = 1000.0,
                  telemetry_rate_hz: float = 100.0, realtime: bool = True,
                  progress_path: str | None = None) -> dict:
    """Record `duration_s` of simulated time; returns the recorder summary.

    progress_path: every 50 ms "t_sim_ns t_wall_ns drain_pid shm_name" of the last push is
    written there, so a parent that kills this process knows what had been pushed and which
    drain process and shared-memory block to watch.
    """
    schema = example_fcs_schema() if role == "fcs" else example_plant_schema()
    # One dashboard for the whole run: both processes send the blueprint of both schemas.
    blueprint = build_blueprint(example_fcs_schema(), example_plant_schema())
    rec = TelemetryRecorder(app_id, recording_id, schema, SinkConfig(rrd_path=rrd_path),
                            telemetry_rate_hz=telemetry_rate_hz, blueprint=blueprint,
                            recording_name=f"synthetic-{role}")
    rec.start()
    row = schema.new_row()
    phases = np.linspace(0.3, 3.0, len(schema))
    period_ns = round(1e9 / loop_rate_hz)
    n_steps = int(duration_s * loop_rate_hz)
    next_progress = 0
    deadline = time.perf_counter_ns()
    for i in range(n_steps):
        if realtime:
            deadline += period_ns
            while (remaining := deadline - time.perf_counter_ns()) > 0:
                if remaining > 300_000:
                    time.sleep((remaining - 200_000) * 1e-9)
        t_sim_ns = i * period_ns
        t_wall_ns = time.time_ns()
        if rec.due(t_sim_ns):
            fill_synthetic(row, t_sim_ns * 1e-9, phases)
            rec.push(t_sim_ns, t_wall_ns, row)
        if i % 1000 == 0:
            rec.push_event(EV_SCENARIO_STEP, float(i // 1000), t_sim_ns, t_wall_ns)
        if i == n_steps // 2:
            rec.push_event(EV_MODE_CHANGE, 1.0, t_sim_ns, t_wall_ns)
            rec.push_event(EV_OVERRUN, 1234.0, t_sim_ns, t_wall_ns)
        if progress_path and t_wall_ns >= next_progress:
            tmp = progress_path + ".tmp"
            with open(tmp, "w") as fh:
                fh.write(f"{t_sim_ns} {t_wall_ns} {rec.drain_pid} {rec.shm_name}\n")
            os.replace(tmp, progress_path)
            next_progress = t_wall_ns + 50_000_000
    return rec.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rrd", required=True)
    ap.add_argument("--role", choices=("fcs", "plant"), default="fcs")
    ap.add_argument("--duration-s", type=float, default=3.0)
    ap.add_argument("--app-id", default="hsv-hil")
    ap.add_argument("--recording-id", default="synthetic")
    ap.add_argument("--telemetry-rate-hz", type=float, default=100.0)
    ap.add_argument("--no-realtime", action="store_true", help="run as fast as possible")
    ap.add_argument("--progress", default=None, help="file receiving the last pushed times")
    args = ap.parse_args(argv)
    summary = run_synthetic(args.rrd, args.role, args.duration_s, app_id=args.app_id,
                            recording_id=args.recording_id,
                            telemetry_rate_hz=args.telemetry_rate_hz,
                            realtime=not args.no_realtime, progress_path=args.progress)
    print(summary, file=sys.stderr)
    return 0 if not summary["rows_dropped"] else 1


if __name__ == "__main__":
    sys.exit(main())
