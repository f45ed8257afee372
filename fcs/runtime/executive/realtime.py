"""Optional real-time settings for the loop's process/thread, each reporting what happened.

Each helper returns an `RtResult(ok, detail)`; nothing here prints: the process prints the
detail once at start-up. Linux semantics: pid 0 in sched_setaffinity / sched_setscheduler
means the *calling thread*, so call these from the thread that runs the loop.

The loops' policy (SCHED_FIFO, mlockall, CPU, switch interval, one line) is fcs.runtime.executive.rt_policy,
built on these. SCHED_FIFO note: a ticker spins for at most the last `spin_margin` of every period (50 us
for the plant: 2 % of a core at 1 kHz); the kernel's RT throttling (sched_rt_runtime_us, default 95 %)
leaves the rest of the system a slice even from a FIFO loop that would spin.

GC choice (`LoopGc`): the hot path creates no container objects, so the cyclic collector
has nothing to find there, but a collection triggered by any allocation elsewhere would
still pause the loop for the whole heap. So during the loop: collect once, gc.freeze() the
start-up heap into the permanent generation (never scanned again), gc.disable(), and let a
low-rate task (e.g. 1 Hz) call `collect_since_freeze`: a full gc.collect() that, thanks to
the freeze, scans only objects made after start-up, so a slow leak of cycles cannot grow
without bound and the pause stays small. Leaving restores the previous state.
"""
from __future__ import annotations

import gc
import os
from dataclasses import dataclass


@dataclass(frozen=True)
class RtResult:
    """ok: whether the setting took effect; detail: what was done or why not."""

    ok: bool
    detail: str


def pin_cpu(cpu: int) -> RtResult:
    """Pin the calling thread to CPU `cpu` (os.sched_setaffinity)."""
    if not hasattr(os, "sched_setaffinity"):
        return RtResult(False, "cpu pinning: os.sched_setaffinity not available on this OS")
    try:
        allowed = os.sched_getaffinity(0)
    except OSError as exc:
        return RtResult(False, f"cpu pinning: cannot read affinity: {exc}")
    if cpu not in allowed:
        return RtResult(False, f"cpu pinning: cpu {cpu} not in allowed set {sorted(allowed)}")
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError as exc:
        return RtResult(False, f"cpu pinning: sched_setaffinity({cpu}) failed: {exc}")
    return RtResult(True, f"pinned to cpu {cpu} (was {sorted(allowed)})")


def unpin_cpu(cpus) -> RtResult:
    """Restore the calling thread's affinity to the set `cpus`."""
    try:
        os.sched_setaffinity(0, set(cpus))
    except (OSError, AttributeError) as exc:
        return RtResult(False, f"cpu affinity restore failed: {exc}")
    return RtResult(True, f"affinity restored to {sorted(cpus)}")


@dataclass(frozen=True)
class PriorityResult(RtResult):
    """RtResult plus what to restore: previous policy, priority and nice value."""

    policy: str = "none"          # "fifo", "nice" or "none"
    prev_policy: int = 0
    prev_priority: int = 0
    prev_nice: int = 0


def raise_priority(fifo_priority: int = 50, nice: int = -10) -> PriorityResult:
    """Try SCHED_FIFO at `fifo_priority` for the calling thread; else lower nice to `nice`.

    Returns which one took effect (policy "fifo" / "nice" / "none") and why not.
    """
    prev_policy = os.sched_getscheduler(0) if hasattr(os, "sched_getscheduler") else 0
    prev_prio = os.sched_getparam(0).sched_priority if hasattr(os, "sched_getparam") else 0
    prev_nice = os.getpriority(os.PRIO_PROCESS, 0)
    reasons = []
    if hasattr(os, "sched_setscheduler") and hasattr(os, "SCHED_FIFO"):
        lo = os.sched_get_priority_min(os.SCHED_FIFO)
        hi = os.sched_get_priority_max(os.SCHED_FIFO)
        prio = min(max(int(fifo_priority), lo), hi)
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            return PriorityResult(True, f"SCHED_FIFO priority {prio}", "fifo",
                                  prev_policy, prev_prio, prev_nice)
        except OSError as exc:
            reasons.append(f"SCHED_FIFO refused ({exc.strerror or exc})")
    else:
        reasons.append("SCHED_FIFO not available on this OS")
    want = int(nice)
    if want >= prev_nice:
        reasons.append(f"nice already {prev_nice} (<= {want})")
    else:
        try:
            os.setpriority(os.PRIO_PROCESS, 0, want)
            got = os.getpriority(os.PRIO_PROCESS, 0)
            if got < prev_nice:
                return PriorityResult(True, "; ".join(reasons) + f"; nice {prev_nice} -> {got}",
                                      "nice", prev_policy, prev_prio, prev_nice)
            reasons.append(f"nice stayed {got}")
        except OSError as exc:
            reasons.append(f"nice {want} refused ({exc.strerror or exc})")
    return PriorityResult(False, "; ".join(reasons), "none", prev_policy, prev_prio, prev_nice)


def restore_priority(result: PriorityResult) -> RtResult:
    """Undo `raise_priority` (policy, priority and nice as they were before)."""
    try:
        if hasattr(os, "sched_setscheduler"):
            os.sched_setscheduler(0, result.prev_policy, os.sched_param(result.prev_priority))
        os.setpriority(os.PRIO_PROCESS, 0, result.prev_nice)
    except OSError as exc:
        return RtResult(False, f"priority restore failed: {exc}")
    return RtResult(True, "priority restored")


class LoopGc:
    """Context manager: collect + freeze + disable the cyclic GC for the loop; restore on exit."""

    def __init__(self) -> None:
        self._was_enabled = gc.isenabled()
        self.frozen = 0

    def __enter__(self) -> "LoopGc":
        self._was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        self.frozen = gc.get_freeze_count()
        gc.disable()
        return self

    def __exit__(self, *exc) -> None:
        gc.unfreeze()
        if self._was_enabled:
            gc.enable()


def collect_since_freeze(tick: int, now_ns: int) -> None:
    """Task callback for a low-rate task: collect the objects made since the last freeze, then freeze the
    survivors too, so each run examines one period's new objects only (a full collection of everything
    made since the loop began cost 430-630 us a second in fig6: over its 200 us budget every time). The
    price: a survivor that later becomes part of a garbage cycle is not collected before the loop ends
    (acyclic garbage is freed by reference counting as ever); the loop allocates nothing on its hot path."""
    gc.collect()
    gc.freeze()
