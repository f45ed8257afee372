"""Perf counters of the executive: per task and for the whole cycle, all preallocated.

Per task: runs, compute time [ns] histogram, interval between starts [ns] histogram,
overruns (compute > budget), faults (the callback raised).
Per cycle: cycles run, compute time, interval between starts, period error (actual start
minus scheduled start) [ns], cycle overruns (compute > base period), slips (a gap of >= 1
tick before this cycle) and ticks skipped, rejected ticks (not after the last one), late
samples (noted by the caller). Coarse per-second overrun and slip counts for plotting.

Accounting identity, held exactly: last_tick - first_tick + 1 == cycles_run + ticks_skipped.
The exact counters are updated at once; the times go raw into two preallocated int64 rings (per
cycle: start, end, scheduled start, and the task if it was the cycle's only one, else -1; per task
run of a cycle with several: task, start, end), which are folded into the histograms with numpy
when a ring is full and whenever the figures are read (`fold()`; every reader below calls it). So a
cycle costs the executive one Python frame and a few int stores (Executive.run_cycle writes the
rings itself; `begin_cycle`/`task_done`/`end_cycle` are the same accounting as methods). The run
count of a cycle's only task is counted at the fold (`task_runs` folds first). `summary()` builds
the JSON-able dict off the hot path.
"""
from __future__ import annotations

import numpy as np

from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.runtime.executive.schedule import ScheduleInfo, TaskSpec

_NS_PER_S = 1_000_000_000
_BIN_NS = 1000  # 1 us bins everywhere
RING_ROWS = 512   # cycles (and task runs) kept raw between folds: small temporaries (4 kB) in the fold
CYC_WORDS = 4     # a cycle's row: start, end, scheduled start, its only task (-1: in the task ring)

# Indices into PerfCounters.counters
C_CYCLES_RUN = 0
C_TICKS_SKIPPED = 1
C_SLIPS = 2
C_CYCLE_OVERRUNS = 3
C_TASK_OVERRUNS = 4
C_TASK_FAULTS = 5
C_REJECTED_TICKS = 6
C_LATE_SAMPLES = 7
C_FIRST_TICK = 8
C_LAST_TICK = 9
C_FIRST_START_NS = 10
C_LAST_START_NS = 11
_N_COUNTERS = 12


def interval_histogram(nominal_ns: int, span_ns: int = 5_000_000) -> LatencyHistogram:
    """1 us bins covering nominal +- min(nominal, span) [ns]; outside goes to under/overflow."""
    half = min(nominal_ns, span_ns)
    return LatencyHistogram(n_bins=2 * half // _BIN_NS, bin_ns=_BIN_NS, lo_ns=nominal_ns - half)


def _counter(index: int, doc: str) -> property:
    """A read-only property: counters[index] as an int."""
    return property(lambda self: int(self.counters[index]), doc=doc)


class PerfCounters:
    """Counters for one executive (task order = table order). max_seconds: length of the
    per-second arrays; later seconds accumulate in the last slot.

    One class of about 25 attributes on purpose: it is a record of preallocated arrays (per
    task: runs, overruns, faults, last start, compute and interval histograms; per cycle:
    three histograms, the counters, the per-second overruns and slips) plus, for each int64
    array the hot path writes, a memoryview of it (`_k`, `_runs`, `_over`, ...: a store
    through a memoryview is a plain int store, cheaper than numpy scalar indexing). Grouping
    them behind sub-objects would add an attribute load to every update on the 1 kHz path.
    """

    def __init__(self, tasks: list[TaskSpec], info: ScheduleInfo, max_seconds: int = 3600) -> None:
        if max_seconds < 1:
            raise ValueError(f"max_seconds must be >= 1, got {max_seconds}")
        self.task_names = tuple(t.name for t in tasks)
        self.budget_ns = tuple(int(round(t.budget_us * 1000)) for t in tasks)
        self.info = info
        self.period_ns = info.period_ns
        n_compute = 2 * info.period_ns // _BIN_NS  # 0 .. 2 periods
        n = len(tasks)
        self._task_compute = tuple(LatencyHistogram(n_compute, _BIN_NS) for _ in range(n))
        self._task_interval = tuple(interval_histogram(d * info.period_ns) for d in info.divisors)
        self._task_runs = np.zeros(n, dtype=np.int64)
        self.task_overruns = np.zeros(n, dtype=np.int64)
        self.task_faults = np.zeros(n, dtype=np.int64)
        self.task_last_start_ns = np.zeros(n, dtype=np.int64)
        self._cycle_compute = LatencyHistogram(n_compute, _BIN_NS)
        self._cycle_interval = interval_histogram(info.period_ns)
        self._period_error = LatencyHistogram(n_compute, _BIN_NS)
        self.counters = np.zeros(_N_COUNTERS, dtype=np.int64)
        self.max_seconds = int(max_seconds)
        self.overruns_per_s = np.zeros(self.max_seconds, dtype=np.int64)
        self.slips_per_s = np.zeros(self.max_seconds, dtype=np.int64)
        self._k = memoryview(self.counters)
        self._runs = memoryview(self._task_runs)
        self._over = memoryview(self.task_overruns)
        self._faults = memoryview(self.task_faults)
        self._tlast = memoryview(self.task_last_start_ns)
        self._ops = memoryview(self.overruns_per_s)
        self._sps = memoryview(self.slips_per_s)
        self._started = False
        self._budget = self.budget_ns
        # Raw rings (flat int64 through memoryviews): cycles (start, end, scheduled, only task or -1),
        # task runs (task, start, end); folded into the histograms by fold().
        self.cyc_raw = np.zeros(CYC_WORDS * RING_ROWS, dtype=np.int64)
        self.tsk_raw = np.zeros(3 * RING_ROWS, dtype=np.int64)
        self.cyc_mv, self.tsk_mv = memoryview(self.cyc_raw), memoryview(self.tsk_raw)
        self.n_cyc = self.n_tsk = 0           # words used in the rings
        self.cyc_cap, self.tsk_cap = CYC_WORDS * RING_ROWS, 3 * RING_ROWS
        self._last_cycle_start = -1           # for the first interval after a fold
        self._last_task_start = [-1] * n
        self._pending_sched = -1

    # ---- hot path -------------------------------------------------------------------------

    def begin_cycle(self, tick: int, start_ns: int, scheduled_ns: int) -> int:
        """Account a cycle about to run `tick` started at `start_ns` [ns] (the rest of its row comes
        with end_cycle). scheduled_ns < 0: no schedule (lockstep without a reference): no period
        error. Returns the ticks skipped before it (>= 0), or -1 if the tick is rejected (not after
        the last tick run; counted, nothing else changes)."""
        k = self._k
        skipped = 0
        if self._started:
            skipped = tick - k[C_LAST_TICK] - 1
            if skipped < 0:
                k[C_REJECTED_TICKS] += 1
                return -1
            if skipped:
                self.note_slip(skipped, start_ns)
        else:
            self.first_cycle(tick, start_ns)
        k[C_LAST_TICK] = tick
        k[C_LAST_START_NS] = start_ns
        k[C_CYCLES_RUN] += 1
        self._pending_start, self._pending_sched = start_ns, scheduled_ns
        return skipped

    def first_cycle(self, tick: int, start_ns: int) -> None:
        self._started = True
        self._k[C_FIRST_TICK] = tick
        self._k[C_FIRST_START_NS] = start_ns

    def note_slip(self, skipped: int, start_ns: int) -> None:
        """A gap of `skipped` ticks before the cycle starting at start_ns."""
        k = self._k
        k[C_SLIPS] += 1
        k[C_TICKS_SKIPPED] += skipped
        self._sps[self._second(start_ns)] += 1

    def task_done(self, i: int, t0_ns: int, t1_ns: int) -> int:
        """Account task `i` run from t0 to t1 [ns]; returns its compute [ns] if it overran, else 0."""
        j = self.n_tsk
        mv = self.tsk_mv
        mv[j] = i
        mv[j + 1] = t0_ns
        mv[j + 2] = t1_ns
        j += 3
        self.n_tsk = j
        if j == self.tsk_cap:
            self.fold()
        self._runs[i] += 1
        dt = t1_ns - t0_ns
        if dt > self._budget[i]:
            self.note_overrun(i, t0_ns)
            return dt
        return 0

    def note_overrun(self, i: int, t0_ns: int) -> None:
        self._over[i] += 1
        self._k[C_TASK_OVERRUNS] += 1
        self._ops[self._second(t0_ns)] += 1

    def task_fault(self, i: int) -> int:
        """Count a fault of task `i`; returns that task's fault count."""
        self._faults[i] += 1
        self._k[C_TASK_FAULTS] += 1
        return self._faults[i]

    def end_cycle(self, start_ns: int, end_ns: int) -> int:
        """Account the whole cycle; returns its compute [ns] if over the base period, else 0."""
        j = self.n_cyc
        mv = self.cyc_mv
        mv[j] = start_ns
        mv[j + 1] = end_ns
        mv[j + 2] = self._pending_sched
        mv[j + 3] = -1
        j += CYC_WORDS
        self.n_cyc = j
        if j == self.cyc_cap:
            self.fold()
        dt = end_ns - start_ns
        if dt > self.period_ns:
            self._k[C_CYCLE_OVERRUNS] += 1
            return dt
        return 0

    def _folded(name: str):
        def get(self):
            self.fold()
            return getattr(self, name)
        return property(get, doc=f"{name[1:]} histogram (folded first)")

    cycle_compute = _folded("_cycle_compute")
    cycle_interval = _folded("_cycle_interval")
    period_error = _folded("_period_error")
    task_compute = _folded("_task_compute")
    task_interval = _folded("_task_interval")

    task_runs = property(lambda self: (self.fold(), self._task_runs)[1], doc="Runs per task (folded first).")

    def fold(self) -> None:
        """The raw rings into the histograms (numpy, a few tens of us per ring of RING_ROWS rows)."""
        n = self.n_cyc // CYC_WORDS
        single = single_runs = None
        if n:
            rows = self.cyc_raw[:CYC_WORDS * n].reshape(n, CYC_WORDS)
            starts = rows[:, 0]
            self._cycle_compute.record_many(rows[:, 1] - starts)
            self._record_intervals(self._cycle_interval, starts, self._last_cycle_start)
            self._last_cycle_start = int(starts[-1])
            sched = rows[:, 2]
            has = sched >= 0
            if np.count_nonzero(has):
                self._period_error.record_many(starts[has] - sched[has])
            only = rows[:, 3]
            if only.max() >= 0:
                single = rows
                single_runs = np.bincount(only[only >= 0], minlength=len(self.task_names))
                self._task_runs += single_runs
            self.n_cyc = 0
        n = self.n_tsk // 3
        tasks = self.tsk_raw[:3 * n].reshape(n, 3) if n else None
        self.n_tsk = 0
        n_tasks = len(self.task_names)
        ran = np.zeros(n_tasks, dtype=np.int64)  # which tasks have runs in either ring: the others cost nothing
        if single_runs is not None:
            ran += single_runs
        if tasks is not None:
            ran += np.bincount(tasks[:, 0], minlength=n_tasks)
        for i in np.flatnonzero(ran).tolist():   # each task's runs in time order, from both rings
            a = single[single[:, 3] == i] if single is not None else None
            b = tasks[tasks[:, 0] == i] if tasks is not None else None
            if a is not None and len(a) and b is not None and len(b):
                t0 = np.concatenate((a[:, 0], b[:, 1]))
                t1 = np.concatenate((a[:, 1], b[:, 2]))
                order = np.argsort(t0, kind="stable")
                t0, t1 = t0[order], t1[order]
            elif a is not None and len(a):
                t0, t1 = a[:, 0], a[:, 1]
            elif b is not None and len(b):
                t0, t1 = b[:, 1], b[:, 2]
            else:
                continue
            self._task_compute[i].record_many(t1 - t0)
            self._record_intervals(self._task_interval[i], t0, self._last_task_start[i])
            self._last_task_start[i] = int(t0[-1])

    @staticmethod
    def _record_intervals(hist: LatencyHistogram, starts: np.ndarray, last: int) -> None:
        """Intervals between consecutive starts (the first from `last`, if there was one)."""
        if last >= 0:
            hist.record(int(starts[0]) - last)
        if len(starts) > 1:
            hist.record_many(starts[1:] - starts[:-1])

    def note_late_sample(self) -> None:
        """Count one sensor sample that arrived too late to be used on time (caller decides)."""
        self._k[C_LATE_SAMPLES] += 1

    def _second(self, t_ns: int) -> int:
        s = (t_ns - self._k[C_FIRST_START_NS]) // _NS_PER_S
        if s < 0:
            return 0
        return s if s < self.max_seconds else self.max_seconds - 1

    # ---- reading (off the hot path) -------------------------------------------------------

    def counter(self, index: int) -> int:
        return int(self.counters[index])

    cycles_run = _counter(C_CYCLES_RUN, "Cycles run.")
    ticks_skipped = _counter(C_TICKS_SKIPPED, "Ticks skipped by slips.")
    slips = _counter(C_SLIPS, "Cycles that came after a gap of >= 1 tick.")
    task_overruns_total = _counter(C_TASK_OVERRUNS, "Task runs over their budget, all tasks.")
    cycle_overruns = _counter(C_CYCLE_OVERRUNS, "Cycles whose compute exceeded the base period.")
    rejected_ticks = _counter(C_REJECTED_TICKS, "Ticks refused (not after the last one run).")

    @property
    def ticks_elapsed(self) -> int:
        """Ticks from the first to the last run, inclusive (= cycles_run + ticks_skipped)."""
        if not self._started:
            return 0
        return self.counter(C_LAST_TICK) - self.counter(C_FIRST_TICK) + 1

    def span_s(self) -> float:
        """Wall span [s] from the first cycle start to one period after the last."""
        if self.cycles_run == 0:
            return 0.0
        span_ns = self.counter(C_LAST_START_NS) - self.counter(C_FIRST_START_NS) + self.period_ns
        return span_ns / _NS_PER_S

    def seconds_used(self) -> int:
        """How many leading slots of the per-second arrays the run covered."""
        if self.cycles_run == 0:
            return 0
        return min(self._second(self.counter(C_LAST_START_NS)) + 1, self.max_seconds)

    def summary(self) -> dict:
        """Everything as a plain JSON-able dict (times in us)."""
        self.fold()
        tasks = {}
        for i, name in enumerate(self.task_names):
            tasks[name] = {
                "rate_hz": self.info.base_rate_hz / self.info.divisors[i],
                "budget_us": self.budget_ns[i] / 1000.0,
                "runs": int(self._task_runs[i]),
                "overruns": int(self.task_overruns[i]),
                "faults": int(self.task_faults[i]),
                "compute_us": self.task_compute[i].summary_us(),
                "interval_us": self.task_interval[i].summary_us(),
            }
        return {
            "base_rate_hz": self.info.base_rate_hz,
            "cycles": self.ticks_elapsed,
            "cycles_run": self.cycles_run,
            "ticks_skipped": self.ticks_skipped,
            "slips": self.slips,
            "overruns": self.task_overruns_total,
            "cycle_overruns": self.cycle_overruns,
            "task_faults": self.counter(C_TASK_FAULTS),
            "rejected_ticks": self.rejected_ticks,
            "late_samples": self.counter(C_LATE_SAMPLES),
            "first_tick": self.counter(C_FIRST_TICK) if self._started else None,
            "last_tick": self.counter(C_LAST_TICK) if self._started else None,
            "span_s": round(self.span_s(), 6),
            "period_error_us": self.period_error.summary_us(),
            "compute_us": self.cycle_compute.summary_us(),
            "interval_us": self.cycle_interval.summary_us(),
            "tasks": tasks,
        }
