"""Where a flight-computer process's start-up time goes: named marks on CLOCK_MONOTONIC.

`fcs.app.main` takes its first mark as the first statement of the module, before any other import,
and then one per phase (imports done, inputs read, node built, ready file written, first sample,
first command). CLOCK_MONOTONIC is one clock for every process of the machine, so a parent that
noted its own clock just before starting the process (a test, `hsv`) can add the interpreter's own
start: `startup.first_command_mono_ns - t_popen_ns` is the whole "started -> commanding" time.
The marks go into the summary (`startup`); they cost one clock read each, off the 1 kHz path.
"""
from __future__ import annotations

import time


class StartupMarks:
    """Named times [ns, CLOCK_MONOTONIC] since `t0_ns` (the module's first statement)."""

    __slots__ = ("t0_ns", "marks")

    def __init__(self, t0_ns: int) -> None:
        self.t0_ns = t0_ns
        self.marks: dict[str, int] = {}

    def mark(self, name: str, t_ns: int | None = None) -> None:
        """Record `name` at t_ns (default now); the first time only."""
        if name not in self.marks:
            self.marks[name] = time.monotonic_ns() if t_ns is None else int(t_ns)

    def summary(self) -> dict:
        """{name}_ms after t0 for each mark, and the absolute times for a parent's own clock."""
        out = {f"{name}_ms": round((t - self.t0_ns) / 1e6, 3) for name, t in self.marks.items()}
        out["t0_mono_ns"] = self.t0_ns
        out.update({f"{name}_mono_ns": t for name, t in self.marks.items()})
        return out
