"""`hsv bench`: the compiled kernels against the reference, side by side in one run (figures, not tests).

Per step, median / p99 [us], each mode its own closed loop on the same scenario, the two interleaved so
both see the same machine (`steps` cycles each, the first 1000 left out):
  - controller step (paper law): FlightComputer.step, fig2, full state (the call from Python included);
  - controller step (limit-aware): the same with the realistic actuators known to the flight computer,
    the two loops advanced alternately cycle by cycle (timed_pair), so their ratio is that of the laws;
  - SMO step (NN form): the observer's step alone on a fig6 run's measurements (reference: NNSMO.advance;
    compiled: fcs.law.kernels.parts.observer_step);
  - UKF 1 kHz step: the estimator's output and advance alone (reference: UKFEstimator; compiled:
    parts.ukf_step), and the UKF correction: the flight computer's 50 Hz estimator task (filterpy, or
    the compiled correction fcs.law.kernels.ukf_correct), on real-step;
  - plant step: PlantSim.advance (RK4, servo), real-step.
Whole runs, x real time: fig6 in process (both modes), its ratio to the scipy baseline
(closed_loop.scipy_baseline), and real-step in process (UKF, realistic sensors and actuators): the
three interleaved three times and the best of each kept, so that a slow phase of the host (up to 2x
within minutes) does not fall on one of them alone.
`profile`: where an in-process fig6 step goes with the compiled kernels: the law's cycle, the plant's
kernel calls, the rest (executive, nodes, the in-memory link's wire emulation, recording).
"""
from __future__ import annotations

import time

import numpy as np

from fcs.icd.wire_units import quantise_command, quantise_sensor
from fcs.law.flight_computer import make_flight_computer
from fcs.law.records import ActuatorCommand, SensorSample
from sim_bridge.plant.plant_sim import make_plant
from sim_bridge.tools.bench.closed_loop import scipy_baseline
from sim_bridge.tools.closed_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario_with

MODES = ("reference", "compiled")
SKIP = 1000


def _pct(ns) -> dict:
    us = np.asarray(ns, dtype=float) / 1e3
    if len(us) == 0:
        return {"p50": None, "p99": None, "n": 0}
    return {"p50": round(float(np.median(us)), 2), "p99": round(float(np.percentile(us, 99)), 2), "n": int(len(us))}


def timed_loop(sc, steps: int) -> dict:
    """A closed loop of `steps` cycles (the plant and flight computer of sc's kernels), each part timed [ns]."""
    plant = make_plant(sc)
    fc = make_flight_computer(sc.fcs, sc.schedule)
    s, wire, cmd = SensorSample(), SensorSample(), ActuatorCommand()
    t_fc, t_pl, t_task = np.zeros(steps, np.int64), np.zeros(steps, np.int64), []
    clock = time.perf_counter_ns
    for k in range(steps):
        plant.sample(s)
        quantise_sensor(s, wire)
        a = clock()
        c = fc.step(wire, k)
        b = clock()
        if fc.estimator.correction_due:
            fc.estimator_task(k)
            t_task.append(clock() - b)
        quantise_command(c, cmd)
        plant.apply(cmd)
        d = clock()
        plant.advance()
        t_fc[k], t_pl[k] = b - a, clock() - d
    return {"fc": t_fc[SKIP:], "plant": t_pl[SKIP:], "task": np.array(t_task[2:], np.int64)}


class _Loop:
    """One closed loop advanced a cycle at a time, its FlightComputer.step timed [ns]."""

    def __init__(self, sc, steps: int) -> None:
        self.plant, self.fc = make_plant(sc), make_flight_computer(sc.fcs, sc.schedule)
        self.s, self.wire, self.cmd = SensorSample(), SensorSample(), ActuatorCommand()
        self.t = np.zeros(steps, np.int64)

    def cycle(self, k: int, clock=time.perf_counter_ns) -> None:
        self.plant.sample(self.s)
        quantise_sensor(self.s, self.wire)
        a = clock()
        c = self.fc.step(self.wire, k)
        self.t[k] = clock() - a
        quantise_command(c, self.cmd)
        self.plant.apply(self.cmd)
        self.plant.advance()


def timed_pair(sc_a, sc_b, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Two closed loops advanced alternately, cycle by cycle: both see the same machine at the same time
    (the host's speed drifts by up to 2x within minutes; blocks of seconds each do not compare)."""
    a, b = _Loop(sc_a, steps), _Loop(sc_b, steps)
    for k in range(steps):
        a.cycle(k)
        b.cycle(k)
    return a.t[SKIP:], b.t[SKIP:]


def _smo_steps(mode: str, steps: int) -> np.ndarray:
    """The NN-form SMO's step alone, fed a fig6 run's measurements and commands [ns]."""
    sc = load_scenario_with("fig6", "compiled", duration_s=steps * 0.001)
    h = run_inprocess(sc).history
    V, hh, q = h["V_fps"].tolist(), h["h_ft"].tolist(), h["q_radps"].tolist()
    dE, thr = h["elevator_rad"].tolist(), h["throttle"].tolist()
    out = np.zeros(len(V), np.int64)
    clock = time.perf_counter_ns
    if mode == "reference":
        from fcs.law.estimation.smo import NNSMO
        obs = NNSMO(sc.fcs.smo)
        obs.reset(hh[0], q[0], 0.0, sc.fcs.trim.alpha_rad)
        for k in range(len(V)):
            a = clock()
            obs.advance(V[k], hh[k], q[k], dE[k], thr[k], 0.001)
            out[k] = clock() - a
        return out[SKIP:]
    from fcs.law.kernels.parts import observer_step
    fc = make_flight_computer(sc.fcs, sc.schedule)
    s = SensorSample()
    s.step, s.V_fps, s.h_ft, s.q_radps, s.valid = 0, V[0], hh[0], q[0], 0x13
    s.elevator_applied_rad, s.throttle_applied = dE[0], thr[0]
    fc.step(s, 0)                                   # started: the observer's state in the buffer
    b = fc._b
    for k in range(len(V)):
        a = clock()
        observer_step(b, V[k], hh[k], q[k], dE[k], thr[k], 0.001)
        out[k] = clock() - a
    return out[SKIP:]


def _ukf_steps(steps: int) -> dict:
    """The UKF's 1 kHz part alone (output + advance), reference and compiled side by side on the same
    samples of a compiled real-step loop [ns]."""
    from fcs.law.estimation.estimator import Estimate
    from fcs.law.estimation.ukf import UKFEstimator
    from fcs.law.kernels.parts import ukf_step
    sc = load_scenario_with("real-step", "compiled", duration_s=steps * 0.001 + 1.0)
    plant = make_plant(sc)
    fc = make_flight_computer(sc.fcs, sc.schedule)      # drives the loop
    twin = make_flight_computer(sc.fcs, sc.schedule)    # its buffer: the compiled UKF measured alone
    ref = UKFEstimator(sc.fcs, auto_correct=False)
    est = Estimate()
    s, wire, cmd = SensorSample(), SensorSample(), ActuatorCommand()
    t_ref, t_cmp = np.zeros(steps, np.int64), np.zeros(steps, np.int64)
    clock = time.perf_counter_ns
    for k in range(steps):
        plant.sample(s)
        quantise_sensor(s, wire)
        c = fc.step(wire, k)
        if k == 0:
            ref.reset(wire)
            twin.step(wire, 0)
        dE, thr = c.elevator_rad, c.throttle
        w = wire
        a = clock()
        ref.output(w, est, 0)
        ref.advance(w, dE, thr, 0.001)
        b = clock()
        ukf_step(twin._b, w.step, w.valid, w.V_fps, w.h_ft, w.gamma_rad, w.alpha_rad, w.q_radps, w.theta_rad,
                 w.elevator_applied_rad, w.throttle_applied, dE, thr, 0.001)
        t_ref[k], t_cmp[k] = b - a, clock() - b
        if ref.correction_due:
            ref.correct(k)
        if twin.estimator.correction_due:
            twin.estimator_task(k)
        if fc.estimator.correction_due:
            fc.estimator_task(k)
        quantise_command(c, cmd)
        plant.apply(cmd)
        plant.advance()
    return {"reference": t_ref[SKIP:], "compiled": t_cmp[SKIP:]}


def _x_realtime(sc) -> float:
    r = run_inprocess(sc)
    return r.steps_run * sc.dt_s / r.wall_s


def profile_inprocess(seconds: float) -> dict:
    """Where an in-process fig6 step goes with the compiled kernels [us per step]: the law's cycle
    (FlightComputer.step), the plant's kernels (PlantSim.advance and sample), the rest."""
    sc = load_scenario_with("fig6", "compiled", duration_s=seconds)
    acc = {"law": 0, "plant": 0}
    clock = time.perf_counter_ns

    def timed(part, fn):
        def call(*a):
            t0 = clock()
            out = fn(*a)
            acc[part] += clock() - t0
            return out
        return call

    t0 = time.perf_counter()
    holder = {}

    def after(k, plant, fc):
        if not holder:
            holder["on"] = True
            fc.step = timed("law", fc.step)
            plant.advance = timed("plant", plant.advance)
            plant.sample = timed("plant", plant.sample)
    r = run_inprocess(sc, after_step=after)
    wall = time.perf_counter() - t0
    n = max(1, r.steps_run)
    empty = _timer_cost_ns()
    law = acc["law"] / n - empty
    plant = acc["plant"] / n - 2 * empty
    total = r.wall_s * 1e9 / n - 3 * empty            # the three wrappers' own cost taken out
    return {"step_us": round(total / 1e3, 2), "law_us": round(law / 1e3, 2), "plant_us": round(plant / 1e3, 2),
            "rest_us": round((total - law - plant) / 1e3, 2), "wall_s": round(wall, 2)}


def _timer_cost_ns() -> float:
    clock = time.perf_counter_ns

    def nothing():
        return None

    def call():
        t0 = clock()
        nothing()
        return clock() - t0
    return float(np.median([call() for _ in range(20000)]))


def run_kernel_bench(steps: int = 20000, loop_seconds: float = 20.0) -> dict:
    """The figures of the module docstring, as a dict for bench.json."""
    half = max(SKIP + 1000, steps // 2)
    parts = {m: {"fc": [], "la": [], "plant": [], "task": [], "smo": []} for m in MODES}
    for _ in range(2):                                  # interleaved, so both modes see the same machine
        for m in MODES:
            p = parts[m]
            paper, la = timed_pair(load_scenario_with("fig2", m, duration_s=half * 0.001 + 1),
                                   load_scenario_with("fig2", m, duration_s=half * 0.001 + 1,
                                                      fcs={"actuators": {"preset": "realistic"}}), half)
            p["fc"].append(paper)
            p["la"].append(la)
            rs = timed_loop(load_scenario_with("real-step", m, duration_s=half * 0.001 + 1), half)
            p["plant"].append(rs["plant"])
            p["task"].append(rs["task"])
            p["smo"].append(_smo_steps(m, half))
    ukf = _ukf_steps(steps)
    out = {"kernels": {}}
    for m in MODES:
        p = {k: np.concatenate(v) for k, v in parts[m].items()}
        out["kernels"][m] = {"controller_step_us": _pct(p["fc"]), "controller_step_limit_aware_us": _pct(p["la"]),
                             "smo_step_us": _pct(p["smo"]), "ukf_step_us": _pct(ukf[m]),
                             "ukf_correction_us": _pct(p["task"]), "plant_step_us": _pct(p["plant"])}
    whole = {(m, key): [] for m in MODES for key in ("fig6_x_realtime", "real_step_x_realtime")}
    scipy_x = []
    seconds = max(2.0, loop_seconds / 3)
    for _ in range(3):              # interleaved, the best of three: the host's slow phases left out alike
        scipy_x.append(scipy_baseline(min(2.0, seconds)))
        for m in MODES:
            whole[(m, "fig6_x_realtime")].append(_x_realtime(load_scenario_with("fig6", m, duration_s=seconds)))
            whole[(m, "real_step_x_realtime")].append(
                _x_realtime(load_scenario_with("real-step", m, duration_s=seconds)))
    for m in MODES:
        k = out["kernels"][m]
        k["limit_aware_vs_paper_median"] = round(k["controller_step_limit_aware_us"]["p50"]
                                                 / k["controller_step_us"]["p50"], 2)
        for key in ("fig6_x_realtime", "real_step_x_realtime"):
            k[key] = round(max(whole[(m, key)]), 2)
        k["fig6_vs_scipy"] = round(k["fig6_x_realtime"] / max(scipy_x), 1)
    out["kernels"]["scipy_baseline_x_realtime"] = round(max(scipy_x), 3)
    out["kernels"]["profile_fig6_compiled"] = profile_inprocess(min(loop_seconds, 10.0))
    return out


def format_kernels(r: dict) -> list[str]:
    """The side-by-side table of run_kernel_bench's figures."""
    k = r["kernels"]
    ref, cmp = k["reference"], k["compiled"]
    lines = [f"  {'kernels, per step':30s} {'reference p50 / p99':>22s}   {'compiled p50 / p99':>22s}   speed-up"]
    names = (("controller step (paper law)", "controller_step_us"),
             ("controller step (limit-aware)", "controller_step_limit_aware_us"),
             ("SMO step (NN form)", "smo_step_us"), ("UKF 1 kHz step", "ukf_step_us"),
             ("UKF correction (50 Hz task)", "ukf_correction_us"), ("plant step (RK4, servo)", "plant_step_us"))
    for label, key in names:
        a, b = ref[key], cmp[key]
        lines.append(f"  {label:30s} {a['p50']:9.2f} / {a['p99']:8.2f} us   {b['p50']:9.2f} / {b['p99']:8.2f} us"
                     f"   {a['p50'] / b['p50']:6.1f}x")
    lines.append(f"  {'limit-aware / paper (median)':30s} {ref['limit_aware_vs_paper_median']:18.2f}x   "
                 f"{cmp['limit_aware_vs_paper_median']:18.2f}x")
    for label, key in (("fig6 in process", "fig6_x_realtime"), ("real-step in process", "real_step_x_realtime")):
        extra = ""
        if key == "fig6_x_realtime":
            extra = (f"   ({ref['fig6_vs_scipy']:.1f}x and {cmp['fig6_vs_scipy']:.1f}x the scipy baseline's "
                     f"{k['scipy_baseline_x_realtime']:.2f}x)")
        lines.append(f"  {label:30s} {ref[key]:14.1f} x real time  {cmp[key]:14.1f} x real time{extra}")
    p = k["profile_fig6_compiled"]
    lines.append(f"  {'fig6 step, compiled':30s} {p['step_us']:.2f} us = law cycle {p['law_us']:.2f} + plant "
                 f"{p['plant_us']:.2f} + framework {p['rest_us']:.2f} (executive, nodes, wire emulation, recording)")
    return lines
