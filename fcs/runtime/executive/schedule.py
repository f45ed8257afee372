"""The executive's task table and its start-up check.

A task runs on base tick `tick` when `tick % divisor == offset`, where
`divisor = base_rate_hz / rate_hz` (an integer) and `0 <= offset < divisor`.

Worst-tick load check (exact, not a bound): every divisor divides the base rate, so the
pattern of due tasks repeats every `hyperperiod = lcm(divisors)` ticks (<= base_rate_hz).
`validate_schedule` adds each task's budget onto the ticks it is due on within one
hyperperiod and requires the heaviest tick (plus `reserve_us` for the executive's own
overhead) to fit in one base period. The error names that tick and the tasks on it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

_NS_PER_S = 1_000_000_000


# duplicates: accepted (docs/duplicates.md): an error class and a frozen record, fcs.law.config's shape only
class ScheduleError(ValueError):
    """The task table is not runnable; the message names the offending task."""


@dataclass(frozen=True)
class TaskSpec:
    """One task: `rate_hz` [Hz], `offset` [base ticks], `budget_us` [us] of compute per run."""

    name: str
    rate_hz: float
    offset: int = 0
    budget_us: float = 100.0


@dataclass(frozen=True)
class ScheduleInfo:
    """What the check found: per-task divisors [base ticks], hyperperiod [base ticks],
    the heaviest tick within it and its summed budgets [us]."""

    base_rate_hz: int
    period_ns: int
    divisors: tuple[int, ...]
    hyperperiod_ticks: int
    worst_tick: int
    worst_load_us: float
    worst_tick_tasks: tuple[str, ...]


def period_ns_for_rate(rate_hz: int) -> int:
    """Base period [ns] for `rate_hz` [Hz]; the rate must give a whole number of ns."""
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, Integral) or rate_hz <= 0:
        raise ScheduleError(f"base rate must be a positive integer Hz, got {rate_hz!r}")
    if _NS_PER_S % int(rate_hz):
        raise ScheduleError(f"base rate {rate_hz} Hz does not give a whole-ns period")
    return _NS_PER_S // int(rate_hz)


def _positive_number(x) -> bool:
    """A finite real number > 0 (a bool is not a number here)."""
    return not isinstance(x, bool) and isinstance(x, Real) and math.isfinite(x) and x > 0


def _divisor(base_rate_hz: int, task: TaskSpec) -> int:
    rate = task.rate_hz
    if not _positive_number(rate):
        raise ScheduleError(f"task {task.name!r}: rate_hz must be a positive number, got {rate!r}")
    if rate > base_rate_hz:
        raise ScheduleError(
            f"task {task.name!r}: rate {rate} Hz exceeds the base rate {base_rate_hz} Hz")
    d = round(base_rate_hz / rate)
    if d < 1 or abs(d * rate - base_rate_hz) > 1e-9 * base_rate_hz:
        raise ScheduleError(
            f"task {task.name!r}: rate {rate} Hz does not divide the base rate {base_rate_hz} Hz")
    return int(d)


def _check_task(base_rate_hz: int, period_us: float, task: TaskSpec) -> int:
    if not isinstance(task, TaskSpec):
        raise ScheduleError(f"task table entries must be TaskSpec, got {task!r}")
    if not isinstance(task.name, str) or not task.name.strip():
        raise ScheduleError(f"task name must be a non-empty string, got {task.name!r}")
    d = _divisor(base_rate_hz, task)
    off = task.offset
    if isinstance(off, bool) or not isinstance(off, Integral):
        raise ScheduleError(f"task {task.name!r}: offset must be an integer tick, got {off!r}")
    if not 0 <= off < d:
        raise ScheduleError(
            f"task {task.name!r}: offset {off} out of range 0..{d - 1} "
            f"(rate {task.rate_hz} Hz runs every {d} base ticks)")
    b = task.budget_us
    if not _positive_number(b):
        raise ScheduleError(f"task {task.name!r}: budget_us must be positive, got {b!r}")
    if b > period_us:
        raise ScheduleError(
            f"task {task.name!r}: budget {b} us exceeds the base period {period_us:g} us")
    return d


def validate_schedule(base_rate_hz: int, tasks, reserve_us: float = 0.0) -> ScheduleInfo:
    """Check the task table; raise ScheduleError naming the offending task, else describe it.

    reserve_us [us]: time kept free on every tick for the executive's own bookkeeping.
    """
    period_ns = period_ns_for_rate(base_rate_hz)
    period_us = period_ns / 1000.0
    tasks = list(tasks)
    if not tasks:
        raise ScheduleError("task table is empty")
    if not (isinstance(reserve_us, Real) and 0 <= reserve_us < period_us):
        raise ScheduleError(f"reserve_us must be in [0, {period_us:g}) us, got {reserve_us!r}")
    seen: set[str] = set()
    divisors = []
    for task in tasks:
        d = _check_task(base_rate_hz, period_us, task)
        if task.name in seen:
            raise ScheduleError(f"task {task.name!r}: duplicate task name")
        seen.add(task.name)
        divisors.append(d)

    hyper = math.lcm(*divisors)  # divides base_rate_hz, so at most base_rate_hz ticks
    load_us = np.zeros(hyper, dtype=np.float64)
    for task, d in zip(tasks, divisors):
        load_us[task.offset::d] += float(task.budget_us)
    worst = int(np.argmax(load_us))
    worst_load = float(load_us[worst])
    on_worst = tuple(t.name for t, d in zip(tasks, divisors) if worst % d == t.offset)
    if worst_load + reserve_us > period_us:
        heaviest = max((t for t in tasks if t.name in on_worst), key=lambda t: t.budget_us)
        raise ScheduleError(
            f"task {heaviest.name!r}: tick {worst} (mod {hyper}) is overbooked: budgets of "
            f"{', '.join(on_worst)} sum to {worst_load:g} us + reserve {reserve_us:g} us "
            f"> period {period_us:g} us")
    return ScheduleInfo(int(base_rate_hz), period_ns, tuple(divisors), hyper, worst, worst_load,
                        on_worst)


# -- a process's static task table ----------------------------------------------------------------
LOOP_RATE = "loop"   # symbolic rate of a TaskRow: the base (loop) rate


@dataclass(frozen=True)
class TaskRow:
    """One row of a process's static task table (F Prime / ArduPilot style): the task, its rate
    [Hz, or a name resolved at start-up: LOOP_RATE or a rate the configuration gives], its offset
    [base ticks], its budget [us, or the name of an option that gives it] and the feature it needs
    ("" = always there; a task whose feature is off is not in the table at all)."""

    name: str
    rate: float | str
    offset: int
    budget_us: float | str
    needs: str = ""


def task_table(rows, base_rate_hz: int, values: dict, features: set) -> list[TaskSpec]:
    """The TaskSpecs of `rows` whose feature is in `features`, with symbolic rates and budgets taken
    from `values` (LOOP_RATE is base_rate_hz). Offsets beyond a task's period wrap (mod its divisor),
    so one table serves every loop rate; validate_schedule checks the result."""
    out = []
    for row in rows:
        if row.needs and row.needs not in features:
            continue
        rate = base_rate_hz if row.rate == LOOP_RATE else values.get(row.rate, row.rate)
        budget = values.get(row.budget_us, row.budget_us)
        if isinstance(rate, str) or isinstance(budget, str):
            raise ScheduleError(f"task {row.name!r}: no value for {rate if isinstance(rate, str) else budget!r}")
        divisor = max(1, int(round(base_rate_hz / rate))) if rate > 0 else 1
        out.append(TaskSpec(row.name, rate, row.offset % divisor, budget))
    return out
