"""The fixed-rate executive: runs a checked task table, one cycle per base tick.

`run_cycle(tick)` runs every task due on `tick` (tick % divisor == offset) in table order,
timing each with the clock, and keeps the perf counters exact. It does not care where the
tick came from:
  * real time: `run()` takes ticks from a `Ticker` and passes each deadline as the
    scheduled start (period error = actual start - deadline);
  * lockstep: the flight computer calls `run_cycle(sample.step)` once per received sensor
    sample (optionally with a reference time as `scheduled_ns`).
Either way a jump in tick numbers is one slip with the gap counted as skipped ticks, and a
tick not after the last one is rejected and counted, so cycles = ticks run + ticks skipped.
A slower task whose tick fell into such a gap is not lost: it runs on the first tick run after its due
tick (once, however many of its ticks the gap held), in table order with the tasks due then, and on its
own grid again after that.

Hot path: no logging, no printing, no new containers. Problems go to `events` (an
`WarningRing`) through per-kind `WarnThrottle`s; `events.drain()` plus `format_event()` turn
them into log lines off the hot path. A task that raises is counted as a fault and the
cycle goes on (`reraise=True` re-raises instead, for development); the last exception of
each task is kept in `last_fault`.
"""
from __future__ import annotations

import threading
from operator import index as _as_int
from typing import Callable

from fcs.runtime.executive import events as ev
from fcs.runtime.executive.events import Event, WarningRing, WarnThrottle
from fcs.runtime.executive.perf import C_CYCLE_OVERRUNS, C_CYCLES_RUN, C_LAST_START_NS, C_LAST_TICK, PerfCounters
from fcs.runtime.executive.schedule import ScheduleError, TaskSpec, validate_schedule

TaskFn = Callable[[int, int], None]  # fn(tick, now_ns)


class Executive:
    """Fixed-rate executive over `tasks` (validated) with `callbacks[name](tick, now_ns)`.

    clock: times the tasks (MonotonicClock for real compute times, FakeClock in tests).
    ticker: source of ticks for `run()`; None if cycles are only triggered externally.
    reserve_us [us]: per-tick time kept out of the budget check for the executive itself.
    timed=False: the same cycles (task table, order, slips, rejected ticks, catch-up, faults, run counts)
    without reading the clock: no compute times, no overruns, tasks get now_ns = 0. The in-process
    closed loop runs on simulated time only, and a clock read costs 0.1-0.3 us here.
    """

    def __init__(self, base_rate_hz: int, tasks: list[TaskSpec], callbacks: dict[str, TaskFn],
                 clock, ticker=None, *, reserve_us: float = 0.0, event_capacity: int = 256,
                 max_seconds: int = 3600, warn_penalty: int = 100,
                 reraise: bool = False, timed: bool = True) -> None:
        tasks = list(tasks)
        self.schedule = validate_schedule(base_rate_hz, tasks, reserve_us)
        names = [t.name for t in tasks]
        missing = [n for n in names if n not in callbacks]
        if missing:
            raise ScheduleError(f"task {missing[0]!r}: no callback given")
        extra = [n for n in callbacks if n not in names]
        if extra:
            raise ScheduleError(f"callback {extra[0]!r}: no such task in the table")
        for n in names:
            if not callable(callbacks[n]):
                raise ScheduleError(f"task {n!r}: callback is not callable")
        if ticker is not None and ticker.period_ns != self.schedule.period_ns:
            raise ScheduleError(f"ticker period {ticker.period_ns} ns != base period "
                                f"{self.schedule.period_ns} ns")
        self.base_rate_hz = int(base_rate_hz)
        self.period_ns = self.schedule.period_ns
        self.tasks = tuple(tasks)
        self.clock = clock
        self.ticker = ticker
        self.reraise = bool(reraise)
        self.perf = PerfCounters(tasks, self.schedule, max_seconds)
        self.events = WarningRing(event_capacity)
        silence = self.base_rate_hz  # a persistent problem: one event per second
        # One throttle per kind of problem, each its own attribute for the hot path.
        self._throttles = tuple(WarnThrottle(warn_penalty, 100 * warn_penalty, silence)
                                for _ in range(5))
        (self._throttle_task, self._throttle_cycle, self._throttle_slip, self._throttle_fault,
         self._throttle_reject) = self._throttles
        self.last_fault: list[BaseException | None] = [None] * len(tasks)
        # Per tick of the hyperperiod, the rows of the tasks due on it, in table order:
        # (index, fn, budget_us). The hot loop looks its tick up instead of testing every task.
        rows = tuple((i, callbacks[t.name], d, t.offset, int(round(t.budget_us)))
                     for i, (t, d) in enumerate(zip(tasks, self.schedule.divisors)))
        hyper = self.schedule.hyperperiod_ticks
        self._hyper = hyper
        self._due = tuple(tuple((i, fn, b) for i, fn, d, off, b in rows if tick % d == off)
                          for tick in range(hyper))
        self._slow = tuple((i, fn, b, d, off) for i, fn, d, off, b in rows if d > 1)
        self._single = tuple(due[0] if len(due) == 1 else None for due in self._due)  # the fast path's ticks
        self.caught_up = 0      # slow-task runs moved to the first tick after a skipped due tick
        self._period_us = self.period_ns // 1000
        self._last_tick_run = None
        self._relaxing = False   # some throttle's level is raised (good cycles lower it)
        self._now = clock.now_ns
        self.timed = bool(timed)
        self._pending_cycles = 0                 # untimed: cycles and runs not yet in the counters
        self._pending_runs = [0] * len(tasks)
        if not self.timed:
            self.run_cycle = self._run_cycle_untimed

    # ---- hot path -------------------------------------------------------------------------

    def run_cycle(self, tick: int, scheduled_ns: int = -1) -> bool:
        """Run the tasks due on `tick`. scheduled_ns [ns]: its scheduled start (-1: none).

        Returns False if the tick was rejected (not after the last tick run). A non-integer
        tick raises TypeError before any counter changes (numpy ints are accepted).
        The clock is read once before the first task and once after each (1 + tasks reads: a read
        costs 0.1-0.3 us on a VM): a task's start is the previous one's end.
        """
        if type(tick) is not int:
            tick = _as_int(tick)
        if type(scheduled_ns) is not int:
            scheduled_ns = _as_int(scheduled_ns)
        now = self._now
        perf = self.perf
        start = now()
        last = self._last_tick_run
        bad = False
        if last is None or tick != last + 1:     # first cycle, a slip or a rejected tick: the long way
            skipped = self._enter(tick, start, scheduled_ns)
            if skipped < 0:
                return False
            bad = skipped > 0
        else:                                     # the usual cycle: perf.begin_cycle inlined
            k = perf._k
            k[C_LAST_TICK] = tick
            k[C_LAST_START_NS] = start
            k[C_CYCLES_RUN] += 1
        self._last_tick_run = tick
        one = self._single[tick % self._hyper]
        if one is not None and not bad:           # the usual cycle: one task, no slip to catch up
            i, fn, budget_us = one
            try:
                fn(tick, start)
            except Exception as exc:  # counted, not fatal: the cycle goes on
                bad = self._on_fault(i, tick, exc)
            t0 = now()
            if t0 - start > perf._budget[i]:
                bad = self._task_overran(i, tick, start, t0, budget_us)
        else:
            i = -1                                # the tasks' rows are in the task ring
            t0 = self._run_tasks(tick, start, last, bad)
            bad = bad or t0 < 0
            t0 = abs(t0)
        j = perf.n_cyc                            # perf.end_cycle inlined; the only task's run is this row
        mv = perf.cyc_mv
        mv[j] = start
        mv[j + 1] = t0
        mv[j + 2] = scheduled_ns
        mv[j + 3] = i
        perf.n_cyc = j + 4
        if j + 4 == perf.cyc_cap:
            perf.fold()
        if t0 - start > self.period_ns:
            perf._k[C_CYCLE_OVERRUNS] += 1
            bad = True
            s = self._throttle_cycle.admit(tick)
            if s >= 0:
                self.events.push(ev.EV_CYCLE_OVERRUN, tick, -1, (t0 - start) // 1000, self._period_us, s)
        if bad:
            self._relaxing = True
        elif self._relaxing:  # a good cycle lowers every raised throttle by one
            raised = False
            for th in self._throttles:
                if th.level:
                    th.level -= 1
                    raised = raised or th.level > 0
            self._relaxing = raised
        return True

    def _enter(self, tick: int, start: int, scheduled_ns: int) -> int:
        """The long way into a cycle (the first, after a slip, or a rejected tick): the ticks skipped
        (>= 0), or -1 if the tick is rejected; events pushed."""
        skipped = self.perf.begin_cycle(tick, start, scheduled_ns)
        if skipped < 0:
            s = self._throttle_reject.admit(tick)
            if s >= 0:
                self.events.push(ev.EV_TICK_REJECTED, tick, -1, self._last_tick_run, 0, s)
        elif skipped:
            s = self._throttle_slip.admit(tick)
            if s >= 0:
                self.events.push(ev.EV_SLIP, tick, -1, skipped, 0, s)
        return skipped

    def _run_cycle_untimed(self, tick: int, scheduled_ns: int = -1) -> bool:
        """run_cycle without the clock (timed=False): the same tasks, counters and events but the times.
        The usual cycle counts in plain ints (`_pending`), flushed into the perf counters by `sync()`
        (the long path and summary() call it)."""
        if type(tick) is not int:
            tick = _as_int(tick)
        last = self._last_tick_run
        due = self._due[tick % self._hyper]
        if last is None or tick != last + 1:
            self.sync()
            skipped = self._enter(tick, 0, -1)
            if skipped < 0:
                return False
            if skipped and last is not None and self._slow:
                due = self._with_missed(last, tick, due)
            runs = self.perf._runs
        else:
            self._pending_cycles += 1
            runs = self._pending_runs
        self._last_tick_run = tick
        for i, fn, _budget in due:
            try:
                fn(tick, 0)
            except Exception as exc:  # counted, not fatal: the cycle goes on
                self._on_fault(i, tick, exc)
            runs[i] += 1
        return True

    def sync(self) -> None:
        """An untimed executive's pending counts into its perf counters (a no-op when timed)."""
        if self._pending_cycles:
            k = self.perf._k
            k[C_CYCLES_RUN] += self._pending_cycles
            k[C_LAST_TICK] = self._last_tick_run
            self._pending_cycles = 0
        runs = self.perf._runs
        for i, n in enumerate(self._pending_runs):
            if n:
                runs[i] += n
                self._pending_runs[i] = 0

    def _run_tasks(self, tick: int, start: int, last, bad: bool) -> int:
        """The tasks of a tick with several (or after a slip, with the ones its gap missed); returns the
        end time [ns], negated if a task overran or failed."""
        perf, now = self.perf, self._now
        runs, budget, mv = perf._runs, perf._budget, perf.tsk_mv
        due = self._due[tick % self._hyper]
        if bad and last is not None and self._slow:
            due = self._with_missed(last, tick, due)
        failed = False
        t0 = start
        for i, fn, budget_us in due:
            try:
                fn(tick, t0)
            except Exception as exc:  # counted, not fatal: the cycle goes on
                failed = self._on_fault(i, tick, exc)
            t1 = now()
            j = perf.n_tsk                        # perf.task_done inlined: the run into the raw ring
            mv[j] = i
            mv[j + 1] = t0
            mv[j + 2] = t1
            perf.n_tsk = j + 3
            if j + 3 == perf.tsk_cap:
                perf.fold()
            runs[i] += 1
            if t1 - t0 > budget[i]:
                failed = self._task_overran(i, tick, t0, t1, budget_us)
            t0 = t1
        return -t0 if failed else t0

    def _task_overran(self, i: int, tick: int, t0: int, t1: int, budget_us: int) -> bool:
        self.perf.note_overrun(i, t0)
        s = self._throttle_task.admit(tick)
        if s >= 0:
            self.events.push(ev.EV_TASK_OVERRUN, tick, i, (t1 - t0) // 1000, budget_us, s)
        return True

    def _with_missed(self, last: int, tick: int, due: tuple) -> tuple:
        """`due` plus the slow tasks due on a tick in (last, tick) that are not due on `tick` itself, in
        table order (the slip path only: it allocates)."""
        missed = []
        for i, fn, b, d, off in self._slow:
            first = last + 1 + (off - last - 1) % d        # the task's first due tick after `last`
            if first < tick and tick % d != off:
                missed.append((i, fn, b))
        if not missed:
            return due
        self.caught_up += len(missed)
        return tuple(sorted(due + tuple(missed), key=lambda row: row[0]))

    def _on_fault(self, i: int, tick: int, exc: Exception) -> bool:
        """Count a task's exception (True: the cycle is a bad one); re-raise it with reraise=True."""
        n = self.perf.task_fault(i)
        self.last_fault[i] = exc
        s = self._throttle_fault.admit(tick)
        if s >= 0:
            self.events.push(ev.EV_TASK_FAULT, tick, i, n, 0, s)
        if self.reraise:
            raise exc
        return True

    def run(self, n_cycles: int | None = None, stop=None) -> int:
        """Run cycles on the ticker until `n_cycles` have run or `stop` says so.

        stop: a threading.Event, or a callable returning True to stop; checked before each
        cycle. Returns the number of cycles run by this call.
        """
        if self.ticker is None:
            raise RuntimeError("Executive.run needs a ticker; in lockstep call run_cycle()")
        if n_cycles is not None and n_cycles < 0:
            raise ValueError(f"n_cycles must be >= 0, got {n_cycles}")
        if isinstance(stop, threading.Event):
            should_stop = stop.is_set
        elif stop is None or callable(stop):
            should_stop = stop
        else:
            raise TypeError("stop must be a threading.Event, a callable or None")
        ticker = self.ticker
        run_cycle = self.run_cycle
        ran = 0
        while n_cycles is None or ran < n_cycles:
            if should_stop is not None and should_stop():
                break
            tick = ticker.wait_next()
            run_cycle(tick, ticker.deadline_ns)
            ran += 1
        return ran

    # ---- off the hot path -----------------------------------------------------------------

    def task_name(self, task_id: int) -> str:
        return self.tasks[task_id].name if 0 <= task_id < len(self.tasks) else "-"

    def format_event(self, e: Event) -> str:
        """One log line for a drained event."""
        more = f" (+{e.suppressed} suppressed)" if e.suppressed else ""
        if e.code == ev.EV_TASK_OVERRUN:
            body = f"task {self.task_name(e.task_id)} ran {e.value} us > budget {e.limit} us"
        elif e.code == ev.EV_CYCLE_OVERRUN:
            body = f"cycle ran {e.value} us > period {e.limit} us"
        elif e.code == ev.EV_SLIP:
            body = f"{e.value} ticks skipped"
        elif e.code == ev.EV_TASK_FAULT:
            exc = self.last_fault[e.task_id] if 0 <= e.task_id < len(self.tasks) else None
            body = f"task {self.task_name(e.task_id)} fault #{e.value}: {exc!r}"
        elif e.code == ev.EV_TICK_REJECTED:
            body = f"tick rejected: not after last tick {e.value}"
        else:
            body = f"event code {e.code} value {e.value} limit {e.limit}"
        return f"[exec] tick {e.tick}: {e.name}: {body}{more}"

    def summary(self) -> dict:
        """Perf counters plus event-ring figures, as a JSON-able dict."""
        self.sync()
        out = self.perf.summary()
        out["slow_tasks_caught_up"] = self.caught_up
        out["events_pushed"] = self.events.pushed
        out["events_dropped"] = self.events.dropped
        out["schedule"] = {
            "hyperperiod_ticks": self.schedule.hyperperiod_ticks,
            "worst_tick": self.schedule.worst_tick,
            "worst_load_us": self.schedule.worst_load_us,
            "worst_tick_tasks": list(self.schedule.worst_tick_tasks),
        }
        return out
