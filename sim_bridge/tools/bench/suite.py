"""Benchmarks behind `hsv bench`: per-step costs and closed-loop speed, as figures, not tests.

- the kernels, reference and compiled side by side (sim_bridge.tools.bench.kernels, under "kernels" in
  bench.json): controller step (paper law, limit-aware), SMO step, UKF 1 kHz step and correction, plant
  step, fig6 and real-step in process, where a compiled fig6 step goes; controller_step_us,
  controller_step_limit_aware_us, smo_step_us, plant_step_us at the top level are the compiled ones
  (the default);
- inprocess_x_realtime: the in-process closed loop of fig6 (SMO in the loop) as a multiple of real time;
- scipy_baseline_x_realtime: the same closed loop written the way a researcher would, with
  scipy.integrate.solve_ivp over each 1 ms controller interval (zero-order hold);
- inprocess_split: the in-process step split into kernels and framework (executive, nodes, wire
  emulation, recording) by ablation, and the framework alone (sim_bridge.tools.bench.framework);
- lockstep_bound_x_realtime: what lockstep over UDP could reach, 1000 us / (in-process step + loopback
  round trip p50 + the four codec passes: encode and decode of a sample and of a command), printed next
  to the lockstep figure with the share of it reached.
"""
from __future__ import annotations

import gc
import platform
import time

import numpy as np
from scipy.integrate import solve_ivp

from fcs.law.flight_computer import FlightComputer
from fcs.law.records import SensorSample
from sim_bridge.plant.model import coeffs, rhs
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario


def pct(samples_ns: np.ndarray) -> dict:
    us = samples_ns / 1e3
    return {"p50": round(float(np.percentile(us, 50)), 2), "p99": round(float(np.percentile(us, 99)), 2),
            "max": round(float(np.max(us)), 2), "n": int(len(us))}


def scipy_baseline(seconds: float) -> float:
    """Closed loop fig6 with solve_ivp (RK45, rtol 1e-8) over each 1 ms ZOH interval; x real time."""
    sc = load_scenario("fig6", duration_s=seconds)
    fc = FlightComputer(sc.fcs, sc.schedule)
    c = coeffs(sc.plant)
    x = sc.initial_state()
    s = SensorSample()
    dt = sc.dt_s

    def f(t, xx, bc, de):
        return rhs(*xx, bc, de, c)

    t0 = time.perf_counter()
    for k in range(sc.n_steps):
        s.step, s.t_us, s.valid = k, k * 1000, 0xFFFF
        s.V_fps, s.h_ft, s.gamma_rad, s.alpha_rad, s.q_radps = x[0], x[1], x[2], x[3], x[4]
        s.theta_rad = x[2] + x[3]
        cmd = fc.step(s, k)
        sol = solve_ivp(f, (k * dt, (k + 1) * dt), x, args=(cmd.throttle, cmd.elevator_rad),
                        rtol=1e-8, atol=1e-10)
        x = sol.y[:, -1]
    wall = time.perf_counter() - t0
    return seconds / wall


def run_bench(steps: int = 20000, loop_seconds: float = 20.0, link: bool = True) -> dict:
    from sim_bridge.tools.bench.kernels import run_kernel_bench
    from sim_bridge.tools.bench.link import lockstep_bench, loopback_rtt_us, telemetry_overhead
    gc.collect()
    kern = run_kernel_bench(steps, loop_seconds)        # reference and compiled side by side (bench/kernels.py)
    cmp = kern["kernels"]["compiled"]
    sc = load_scenario("fig6", duration_s=loop_seconds)
    r = run_inprocess(sc)
    base_s = min(2.0, loop_seconds)
    scipy_x = scipy_baseline(base_s)
    inproc_x = r.steps_run * sc.dt_s / r.wall_s
    out = {
        "machine": {"python": platform.python_version(), "machine": platform.machine(),
                    "processor": platform.processor() or "unknown"},
        "controller_step_us": cmp["controller_step_us"],                 # the default (compiled) kernels
        "controller_step_limit_aware_us": cmp["controller_step_limit_aware_us"],
        "limit_aware_vs_paper_median": cmp["limit_aware_vs_paper_median"],
        "smo_step_us": cmp["smo_step_us"],
        "plant_step_us": cmp["plant_step_us"],
        **kern,
        "inprocess_x_realtime": round(inproc_x, 2),
        "inprocess_scenario": "fig6",
        "scipy_baseline_x_realtime": round(scipy_x, 3),
        "scipy_baseline_seconds": base_s,
        "inprocess_vs_scipy_ratio": round(inproc_x / scipy_x, 1),
        "inprocess_step_us": round(1e3 / inproc_x, 2),
    }
    from sim_bridge.tools.bench.framework import inprocess_split
    out["inprocess_split"] = inprocess_split("fig6", min(0.5, loop_seconds))
    if link:
        from sim_bridge.tools.bench.codec import run as codec_run
        out.update(lockstep_bench(loop_seconds))
        out["loopback_rtt_us"] = loopback_rtt_us()
        codec = codec_run(5000)
        out["codec_passes_us"] = round(sum(codec[k] for k in ("encode_sensor", "decode_sensor", "encode_command",
                                                                "decode_command")), 2)
        bound_us = out["inprocess_step_us"] + out["loopback_rtt_us"]["p50"] + out["codec_passes_us"]
        out["lockstep_bound_x_realtime"] = round(1000.0 / bound_us, 2)
        if "lockstep_x_realtime" in out:
            out["lockstep_of_bound_pct"] = round(100.0 * out["lockstep_x_realtime"] / out["lockstep_bound_x_realtime"], 1)
        out.update(telemetry_overhead())
    return out


def format_bench(r: dict) -> str:
    def row(name, d):
        return f"  {name:24s} p50 {d['p50']:8.2f} us   p99 {d['p99']:8.2f} us   max {d['max']:9.2f} us"

    from sim_bridge.tools.bench.kernels import format_kernels
    lines = ["hsv bench", *format_kernels(r),
             f"  {'in-process loop (fig6)':24s} {r['inprocess_x_realtime']:8.1f} x real time",
             f"  {'scipy solve_ivp baseline':24s} {r['scipy_baseline_x_realtime']:8.2f} x real time "
             f"(ratio {r['inprocess_vs_scipy_ratio']:.0f}x)"]
    if "inprocess_split" in r:
        from sim_bridge.tools.bench.framework import format_split
        lines.append(format_split(r["inprocess_split"]))
    if "lockstep_x_realtime" in r:
        ls = r["lockstep_step_us"]
        lines.append(f"  {'lockstep over UDP (fig6)':24s} {r['lockstep_x_realtime']:8.1f} x real time; one step "
                     f"p50 {ls['p50']} us, p99 {ls['p99']} us")
        lines.append(f"  {'lockstep bound':24s} {r['lockstep_bound_x_realtime']:8.1f} x real time = 1000 us / (in-process "
                     f"step {r['inprocess_step_us']} + loopback round trip p50 {r['loopback_rtt_us']['p50']} + codec "
                     f"passes {r['codec_passes_us']} us): lockstep reaches {r.get('lockstep_of_bound_pct')} % of it "
                     f"(target >= 85 %)")
    if "telemetry_overhead_pct" in r:
        on, off = r["cycle_compute_telemetry_on_us"], r["cycle_compute_telemetry_off_us"]
        lines.append(f"  {'fcs cycle, telemetry':24s} off p50 {off['p50']} us, on p50 {on['p50']} us: "
                     f"overhead {r['telemetry_overhead_pct']:+.1f} % (median)")
    return "\n".join(lines)
