"""Warm the law's code paths before a loop starts: a few cycles of a throw-away flight computer.

A flight computer's first cycles take paths the later ones do not (the filters' initialisation from the
first sample runs on the compiled law's reference twin; numba's first call of a kernel types its
arguments; numpy imports some modules on first use; every object's first attribute look-ups). In a
real-time process that is 5-15 ms in its first control cycle: the plant's next samples pass, the
cycle slips, and the observer is re-seeded at the start of the flight. `warm_up_law` runs those paths
on a flight computer of the same configuration that is then dropped: the flight's own one starts from
the state it was built with (no shared state: the law uses no global random numbers or caches).
"""
from __future__ import annotations

import time

from fcs.law.config import FcsConfig
from fcs.law.flight_computer import make_flight_computer
from fcs.law.records import VALID_FULL_STATE, SensorSample
from fcs.law.control.commands import CommandSchedule

WARM_CYCLES = 45         # past the estimator's first correction (50 Hz: every 20 cycles) twice


def trim_sample(cfg: FcsConfig, schedule: CommandSchedule, step: int) -> SensorSample:
    """A sample at the mission's start (schedule.V0_fps, h0_ft) in the trim cfg knows, step `step` (dt_s
    apart), every channel measured."""
    s = SensorSample()
    s.step = step
    s.t_us = int(round(step * cfg.dt_s * 1e6))
    s.V_fps, s.h_ft = schedule.V0_fps, schedule.h0_ft
    s.alpha_rad = s.theta_rad = cfg.trim.alpha_rad
    s.elevator_applied_rad = cfg.trim.elevator_rad
    s.throttle_applied = cfg.trim.throttle
    s.valid = VALID_FULL_STATE
    return s


def prepare_law(cfg: FcsConfig, schedule: CommandSchedule) -> list[str]:
    """What a flight-computer process does before its loop: load the compiled kernels (if cfg asks for
    them) and warm the law up; the log lines that say so."""
    lines = []
    if cfg.kernels == "compiled":       # numba and the compiled law: loaded now, never in the loop
        from fcs.law.kernels.kset import LAW, modules_for
        lines.append(LAW.load_for_process(modules_for(cfg)))
    warm_s = warm_up_law(cfg, schedule)
    lines.append(f"law warmed up: {WARM_CYCLES} cycles of a throw-away flight computer in {warm_s * 1e3:.1f} ms")
    return lines


def warm_up_law(cfg: FcsConfig, schedule: CommandSchedule, cycles: int = WARM_CYCLES) -> float:
    """Run `cycles` control cycles, their estimator task, and a safe-mode entry and exit on a throw-away
    flight computer of `cfg`; the seconds it took."""
    t0 = time.perf_counter()
    fc = make_flight_computer(cfg, schedule)
    for k in range(cycles):
        s = trim_sample(cfg, schedule, k)
        if k == cycles // 2:
            fc.enter_safe_mode()
            fc.leave_safe_mode(s)
        fc.step(s, k)
        fc.estimator_task(k)
    fc.state()
    return time.perf_counter() - t0
