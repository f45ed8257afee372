"""Where a real-time control cycle's time goes: one row of timestamps per cycle, folded into histograms.

A cycle writes the CLOCK_MONOTONIC time [ns] at each of its marks into the current row of a
preallocated int64 ring (`row[j + mark] = now()`: a clock read and a store, about 0.1 us; nothing
allocated), and `commit()` moves to the next row. When the ring is full, and whenever the figures are
read, the rows are folded with numpy into one histogram per phase: the phase between mark i and mark
i + 1 lasts row[i + 1] - row[i]. Every mark is written on every cycle (a phase that did nothing lasts
0), so each phase's histogram counts every cycle.

The flight computer's marks (fcs.app.pacer writes the first four, the control task the rest):
  wait      the previous cycle's end -> its sample's kernel arrival stamp (or the deadline: stale)
  wake      arrival -> the process running again (ppoll returned)
  receive   ppoll's return -> the sample read, verified (CRC, signature, replay) and decoded
  dispatch  decoded -> the control task starting (the executive's own bookkeeping before it)
  watchdog  the stall / stale-sample / sensor-silence checks
  law       the flight computer's step (estimator propagation, guidance, DSC, PI, command filters)
  send      encode, sign, send the command
  record    the history row (after the send: it is not on the sample-to-command path)
  after     the row recorded -> the next wait starting (the other tasks of the tick and the executive's
            end of cycle; the tasks are also timed one by one in the task table)
"""
from __future__ import annotations

import numpy as np

from fcs.runtime.executive.histogram import LatencyHistogram

RING_ROWS = 256
PHASE_BIN_NS = 1000
PHASE_BINS = 5000          # 1 us bins up to 5 ms; beyond is the overflow bin (exact max kept)


class PhaseRing:
    """Rows of `len(marks)` timestamps; phases are the gaps between consecutive marks."""

    __slots__ = ("marks", "phases", "n_marks", "raw", "row", "j", "_cap", "_hists", "_ok", "cycles")

    def __init__(self, marks: tuple[str, ...], phases: tuple[str, ...]) -> None:
        if len(phases) != len(marks) - 1:
            raise ValueError(f"{len(marks)} marks bound {len(marks) - 1} phases, got {len(phases)} names")
        self.marks, self.phases, self.n_marks = tuple(marks), tuple(phases), len(marks)
        self.raw = np.zeros(RING_ROWS * self.n_marks, dtype=np.int64)
        self.row = memoryview(self.raw)      # the hot path writes row[j + mark]
        self.j = 0                           # offset of the current row
        self._cap = RING_ROWS * self.n_marks
        self._hists = tuple(LatencyHistogram(PHASE_BINS, PHASE_BIN_NS) for _ in phases)
        self._ok = np.ones(RING_ROWS, dtype=bool)
        self.cycles = 0

    def commit(self) -> None:
        """The current row is complete: start the next one (fold when the ring is full)."""
        j = self.j + self.n_marks
        self.cycles += 1
        if j == self._cap:
            self.j = j
            self.fold()
        else:
            self.j = j

    def fold(self) -> None:
        """Committed rows into the histograms (numpy, off the per-cycle path)."""
        n = self.j // self.n_marks
        if n:
            rows = self.raw[: n * self.n_marks].reshape(n, self.n_marks)
            d = np.diff(rows, axis=1)
            ok = self._ok[:n]
            np.all(rows > 0, axis=1, out=ok)   # a row with an unwritten mark (start-up) is left out
            for i, h in enumerate(self._hists):
                h.record_many(d[ok, i])
        self.j = 0

    def histograms(self) -> dict[str, LatencyHistogram]:
        self.fold()
        return dict(zip(self.phases, self._hists))

    def summary(self) -> dict:
        """{phase: {count, mean, p50, p99, max, ...} [us]} in cycle order."""
        return {name: h.summary_us() for name, h in self.histograms().items()}


FCS_MARKS = ("wait_start", "arrived", "woke", "decoded", "task_start", "watched", "law_done", "sent", "recorded",
             "end")
FCS_PHASES = ("wait", "wake", "receive", "dispatch", "watchdog", "law", "send", "record", "after")
(M_WAIT_START, M_ARRIVED, M_WOKE, M_DECODED, M_TASK_START, M_WATCHED, M_LAW_DONE, M_SENT,
 M_RECORDED, M_END) = range(len(FCS_MARKS))


def fcs_phase_ring() -> PhaseRing:
    """The flight computer's ring: the pacer writes wait_start .. decoded and, when the next wait starts,
    `end`; the control task writes task_start .. sent."""
    return PhaseRing(FCS_MARKS, FCS_PHASES)


def format_phase_table(phases: dict, cycle_us: dict | None = None, budget_us: float | None = None) -> str:
    """The phase rows of `hsv timing`: p50 / p99 / max [us] and the share of the median cycle."""
    lines = [f"  {'control cycle by phase [us]':<28}{'p50':>8}{'p99':>8}{'max':>9}{'mean':>8}{'share':>7}"]
    busy = [name for name in phases if name != "wait"]
    total_mean = sum((phases[n].get("mean") or 0.0) for n in busy) or None
    for name, d in phases.items():
        mean = d.get("mean")
        share = "" if name == "wait" or not total_mean or mean is None else f"{100 * mean / total_mean:6.0f}%"
        lines.append(f"  {name:<28}{_f(d.get('p50'))}{_f(d.get('p99'))}{_f(d.get('max'), 9)}{_f(mean)}{share:>7}")
    if total_mean:
        lines.append(f"  {'busy (all but wait), mean':<28}{'':>8}{'':>8}{'':>9}{total_mean:8.1f}")
    return "\n".join(lines)


def _f(v, width: int = 8) -> str:
    return f"{'-':>{width}}" if v is None else f"{v:>{width}.1f}"
