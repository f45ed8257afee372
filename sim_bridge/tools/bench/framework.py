"""The in-process step split into kernels and framework, for `hsv bench` (figures, not tests).

One in-process step (sim_bridge.tools.inprocess_loop) is the plant node's cycle and the flight computer
node's cycle: the kernels (the law's step, the plant's sensor sample, integration and envelope check)
and the framework around them. The split is measured by ablation in the same process, in interleaved
rounds (the host's speed drifts): the same scenario flown
  full          as `hsv run` flies it in process;
  no recording  the recorders' row copies replaced by a no-op;
  no executive  each node's cycle called directly instead of through its executive (task dispatch,
                perf counters, clock reads);
  no wire       the in-memory link hands the records over as they are instead of through the wire's
                float32 quantisation (fcs.icd.wire_units);
  kernels       only fc.step, plant.sample / apply / advance / diverged in a bare loop.
Each part is the full step minus the step without it (per step, the fastest of many short rounds: the
host's stalls only ever add time, so the minimum is the figure least disturbed by them); `nodes` is the
rest of the framework (the nodes' own per-cycle code: the control and vehicle tasks around the kernels).
In context the framework's code runs on caches the kernels have just used (a law in Python executes
thousands of bytecodes a step), so its parts cost several times what they cost alone; `framework_alone_us`
is the same framework flown with kernels that do nothing (the law's step returns its command, the plant
neither samples nor integrates): the framework's share once the kernels are single compiled calls.
"""
from __future__ import annotations

import time

import numpy as np

from fcs.law.records import SensorSample
from sim_bridge.tools import inprocess_loop
from sim_bridge.tools.scenario import load_scenario


def _noop(*_args) -> None:
    return None


def _copy_sensor(s, out) -> None:
    out.copy_from(s)


def _copy_command(c, out) -> None:
    out.copy_from(c)


def _flown(sc, variant: str) -> float:
    """Wall time per step [us] of one in-process flight of `sc` in `variant`."""
    if variant == "kernels":
        return _kernels_only(sc)
    plant, fcs = inprocess_loop.build_inprocess(sc)
    if variant == "no recording":
        fcs.rec.record = _noop
        plant.hist.record_truth = plant.hist.record_command = _noop
    elif variant == "no executive":
        vehicle, control = plant._vehicle, fcs._control

        def plant_cycle(k, f=vehicle):
            f(k, 0)

        def fcs_cycle(k, f=control):
            f(k, 0)
        plant.cycle, fcs.cycle = plant_cycle, fcs_cycle
    saved = inprocess_loop.quantise_sensor, inprocess_loop.quantise_command
    if variant == "no wire":
        inprocess_loop.quantise_sensor, inprocess_loop.quantise_command = _copy_sensor, _copy_command
    try:
        wall = inprocess_loop.fly_inprocess(plant, fcs)
    finally:
        inprocess_loop.quantise_sensor, inprocess_loop.quantise_command = saved
    return wall / max(1, plant.k) * 1e6


def _kernels_only(sc) -> float:
    plant, fcs = inprocess_loop.build_inprocess(sc)
    sim, fc = plant.sim, fcs.fc
    s = SensorSample()
    n = plant.n
    t0 = time.perf_counter()
    for k in range(n):
        sim.sample(s)
        cmd = fc.step(s, k)
        sim.apply(cmd)
        sim.advance()
        if sim.diverged():
            break
    return (time.perf_counter() - t0) / max(1, n) * 1e6


def _framework_alone(sc) -> float:
    """Wall time per step [us] of the in-process loop with do-nothing kernels."""
    plant, fcs = inprocess_loop.build_inprocess(sc)
    fc, sim = fcs.fc, plant.sim
    cmd = fc.cmd

    def step(s, tick):
        cmd.step = tick
        return cmd

    def sample(out):
        out.step = sim.step_index

    def advance():
        sim.step_index += 1

    fc.step, sim.sample, sim.advance = step, sample, advance
    sim.diverged = lambda: ""
    wall = inprocess_loop.fly_inprocess(plant, fcs)
    return wall / max(1, plant.k) * 1e6


VARIANTS = ("full", "no recording", "no executive", "no wire", "kernels")


def inprocess_split(scenario: str = "fig6", seconds: float = 0.5, rounds: int = 15) -> dict:
    """{step_us, kernels_us, framework_us, parts_us: {executive, nodes, wire, recording}, rounds} [us per step]."""
    sc = load_scenario(scenario, duration_s=seconds)
    times = {v: [] for v in VARIANTS}
    _flown(sc, "full")                      # warm up: imports, caches, first-call paths
    for _ in range(rounds):
        for v in VARIANTS:
            times[v].append(_flown(sc, v))
    alone = []
    for _ in range(rounds):
        alone.append(_framework_alone(sc))
    med = {v: float(np.min(times[v])) for v in VARIANTS}
    full = med["full"]
    parts = {"executive": full - med["no executive"], "wire": full - med["no wire"],
             "recording": full - med["no recording"]}
    framework = full - med["kernels"]
    parts["nodes"] = framework - sum(parts.values())
    r2 = lambda x: round(x, 2)  # noqa: E731
    return {"scenario": scenario, "step_us": r2(full), "kernels_us": r2(med["kernels"]),
            "framework_us": r2(framework), "parts_us": {k: r2(v) for k, v in parts.items()},
            "framework_alone_us": r2(float(np.min(alone))),
            "rounds": rounds, "variants_us": {v: r2(x) for v, x in med.items()}}


def format_split(r: dict) -> str:
    p = r["parts_us"]
    return (f"  {'in-process step (' + r['scenario'] + ')':24s} {r['step_us']:8.2f} us = kernels {r['kernels_us']:.2f} + "
            f"framework {r['framework_us']:.2f} (executive {p['executive']:.2f}, nodes {p['nodes']:.2f}, "
            f"wire emulation {p['wire']:.2f}, recording {p['recording']:.2f})\n"
            f"  {'framework alone':24s} {r['framework_alone_us']:8.2f} us a step (the same loop with do-nothing kernels; "
            f"target <= 5 us)")
