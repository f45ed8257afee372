"""The real-time policy of a loop process (the plant, a flight computer, the timing floor), by default on.

What a loop asks of the OS, each taken where the OS allows it and said in one line at start-up:
  * SCHED_FIFO at `priority` for the loop's thread (the kernel runs it before every ordinary task the
    moment it is runnable; without the privilege: today's SCHED_OTHER, and the line says why);
  * mlockall(MCL_CURRENT | MCL_FUTURE): no page fault on the hot path (only with CAP_IPC_LOCK or an
    unlimited RLIMIT_MEMLOCK: under a finite limit MCL_FUTURE would make later allocations fail);
  * the loop on its own CPU (`cpu`, chosen by `plan_cpus` when there are enough CPUs for every loop
    and one more for the helpers), else wherever the scheduler puts it;
  * the GIL's switch interval down to 0.5 ms: a helper thread of the process (checkpoint writer,
    telemetry supervisor) that holds the GIL when the loop wakes hands it over within that time, not
    CPython's default 5 ms. Helper threads keep the loop's policy on purpose: a helper holding the GIL
    at a lower priority than some other task would keep the loop waiting (priority inversion).
The waits are absolute (clock_nanosleep, ppoll: fcs.runtime.executive.sleep) with at most a short spin;
the telemetry drains run at nice 19 (fcs.runtime.telemetry.drain_process). gc as before (LoopGc).
`--no-rt` (`enabled=False`) keeps SCHED_OTHER, no lock, no pinning, the default switch interval.
"""
from __future__ import annotations

import ctypes
import os
import resource
import sys
from dataclasses import dataclass

from fcs.runtime.executive.realtime import pin_cpu

MCL_CURRENT, MCL_FUTURE = 1, 2
RT_SWITCH_INTERVAL_S = 0.0005
LOOP_ORDER = ("fcs", "plant", "standby")   # who gets a CPU of its own first


@dataclass(frozen=True)
class RtStatus:
    """What took effect: policy ("SCHED_FIFO 50" / "SCHED_OTHER"), memory locked, the CPU (None: not
    pinned), and the one line the process prints."""

    fifo: bool
    priority: int
    locked: bool
    cpu: int | None
    line: str

    def summary(self) -> dict:
        return {"sched_fifo": self.fifo, "priority": self.priority if self.fifo else None,
                "memory_locked": self.locked, "cpu": self.cpu, "detail": self.line}


def plan_cpus(loops, allowed=None) -> dict[str, int | None]:
    """CPU of each loop of a run (`loops`: names of LOOP_ORDER): its own CPU, the highest numbers first,
    when the machine has at least one CPU per loop plus one left for the helpers (telemetry drains,
    the timing floor, the tools); else None for all (the scheduler places them; under SCHED_FIFO it
    moves a woken loop to a CPU running only ordinary tasks)."""
    cpus = sorted(os.sched_getaffinity(0) if allowed is None else allowed)
    loops = [name for name in LOOP_ORDER if name in set(loops)]
    if len(cpus) < len(loops) + 1:
        return {name: None for name in loops}
    return {name: cpus[-1 - i] for i, name in enumerate(loops)}


def _lock_memory() -> str:
    """'' if all memory is locked now and later, else why not."""
    soft, _hard = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    if os.geteuid() != 0 and soft != resource.RLIM_INFINITY:
        return f"not locked (RLIMIT_MEMLOCK {soft // 1024} KiB and no CAP_IPC_LOCK)"
    try:
        libc = ctypes.CDLL(None, use_errno=True)   # the process's own symbols: libc, no ldconfig subprocess
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
            return f"not locked (mlockall: {os.strerror(ctypes.get_errno())})"
    except (OSError, AttributeError) as exc:
        return f"not locked ({exc})"
    return ""


def apply_loop_policy(enabled: bool = True, priority: int = 50, cpu: int | None = None) -> RtStatus:
    """Take the real-time policy for the calling thread (call it from the loop's thread, before the loop)."""
    if not enabled:
        return RtStatus(False, 0, False, None, "real time off (--no-rt): SCHED_OTHER, memory not locked, "
                                               "not pinned")
    notes = []
    fifo = False
    if hasattr(os, "sched_setscheduler") and hasattr(os, "SCHED_FIFO"):
        prio = min(max(int(priority), os.sched_get_priority_min(os.SCHED_FIFO)),
                   os.sched_get_priority_max(os.SCHED_FIFO))
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            fifo = True
        except OSError as exc:
            notes.append(f"SCHED_FIFO refused ({exc.strerror or exc}; it needs root, CAP_SYS_NICE or an "
                         f"rtprio limit), running as SCHED_OTHER")
    else:
        prio = 0
        notes.append("SCHED_FIFO not available on this OS, running as SCHED_OTHER")
    why_not = _lock_memory()
    if why_not:
        notes.append(f"memory {why_not}")
    pinned = None
    if cpu is not None and cpu >= 0:
        r = pin_cpu(cpu)
        if r.ok:
            pinned = cpu
        else:
            notes.append(r.detail)
    sys.setswitchinterval(RT_SWITCH_INTERVAL_S)
    took = [f"SCHED_FIFO {prio}" if fifo else "SCHED_OTHER", "memory locked" if not why_not else "",
            f"cpu {pinned}" if pinned is not None else "not pinned", "GIL switch 0.5 ms"]
    line = "real time: " + ", ".join(t for t in took if t)
    if notes:
        line += "; " + "; ".join(notes)
    return RtStatus(fifo, prio if fifo else 0, not why_not, pinned, line)
