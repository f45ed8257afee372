"""A real-time flight computer in process: `fc.step` on EVERY tick with the newest sample it has.

The plant makes sample k at tick k. A seeded pattern decides how it reaches the flight computer:
on time (before the cycle of tick k), one tick late (after that cycle, before the next) or lost.
At each tick the flight computer runs with the newest sample that has arrived: its own, or - when
that one is late or lost - the previous one again (stale, s.step < tick); a late sample is used at
the next tick only if its successor is late too (then with lag 1). The command of tick k is applied
over [t_k, t_k+1], through the same float32 wire as the in-process runner (sim_bridge.tools.inprocess_loop); the
UKF's slow task runs on the executive's ticks. With every sample on time this is exactly the
in-process loop.
"""
from __future__ import annotations

import numpy as np

from fcs.law.flight_computer import make_flight_computer
from fcs.law.records import ActuatorCommand, SensorSample
from fcs.icd.wire_units import quantise_command, quantise_sensor
from fcs.app.node import FCS_TASKS
from fcs.app.recorder import FcsRecorder
from sim_bridge.app.history import History, merge_histories
from sim_bridge.plant.plant_sim import make_plant

ON_TIME, LATE, LOST = 0, 1, 2


def arrival_pattern(n: int, seed: int, late: float = 0.04, lost: float = 0.005) -> np.ndarray:
    """ON_TIME / LATE / LOST per sample (sample 0 always on time), seeded."""
    u = np.random.default_rng(seed).random(n)
    pat = np.where(u < late, LATE, np.where(u < late + lost, LOST, ON_TIME))
    pat[0] = ON_TIME
    return pat


def fly_every_tick(sc, pattern: np.ndarray | None = None, skip_ticks=(), probe=None):
    """(history, flight computer, diverged) of scenario `sc` flown with `pattern` (None: all on time).

    skip_ticks: ticks without a cycle (a slip: the plant holds the last command);
    probe(k, fc): called after the cycle of tick k."""
    plant = make_plant(sc)
    fc = make_flight_computer(sc.fcs, sc.schedule)   # the kernels the scenario asks for, as in process
    rate = fc.estimator.correct_rate_hz          # the estimator task's row of the fcs task table
    div = int(round(1.0 / (rate * sc.dt_s))) if rate else 0
    off = next(r.offset for r in FCS_TASKS if r.name == "estimator") % div if div else 0
    n = sc.n_steps
    hist, rec = History(n), FcsRecorder(n)
    truth, wire = SensorSample(), SensorSample()
    newest, late_one = SensorSample(), SensorSample()
    have_late = False
    cmd_seen = ActuatorCommand()
    diverged = ""
    for k in range(n):
        plant.sample(truth)
        quantise_sensor(truth, wire)
        fate = ON_TIME if pattern is None else int(pattern[k])
        if fate == ON_TIME:
            newest.copy_from(wire)          # newer than any late one still in flight
            have_late = False
        elif have_late:
            newest.copy_from(late_one)      # last tick's late sample is the newest there is now
            have_late = False
        if fate == LATE:
            late_one.copy_from(wire)        # arrives after this tick's cycle
            have_late = True
        if k in skip_ticks:
            cmd = fc.cmd
        else:
            cmd = fc.step(newest, k)
            if div and k % div == off:
                fc.estimator_task(k)
        if probe is not None:
            probe(k, fc)
        quantise_command(cmd, cmd_seen)
        hist.record_truth(k, k * sc.dt_s, plant.integ.x)
        hist.record_command(k, cmd_seen.elevator_rad, cmd_seen.throttle)
        rec.record(k, fc.signals)
        plant.apply(cmd_seen)
        plant.advance()
        diverged = plant.diverged()
        if diverged:
            break
    return merge_histories(hist.result(), rec.result()), fc, bool(diverged)
