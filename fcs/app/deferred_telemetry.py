"""Telemetry built after a warm restart has taken over, so that taking over does not wait for it.

A resumed fcs (`--resume`) must command within 300 ms of its start; building its telemetry (its
modules, the schema, the recorder) and starting the drain process (which imports rerun) cost 50 ms
and more of that. `DeferredTelemetry` stands in the node's place of the telemetry from the start
(the task table keeps its telemetry task) and builds and starts the real one (`build()`, in a helper
thread of fcs.app.main, once the first command has gone out). Until then its task, events and reject
reports do nothing: those rows are in fcs_history_resumed.npz, not in the .rrd, and the summary
says from which step the recording starts (`deferred_until_step`).
"""
from __future__ import annotations


class _NotYet:
    """The recorder's place before the real telemetry exists."""

    problems: list = []

    def summary(self) -> dict:
        return {"enabled": False, "rows_sent": 0, "rows_dropped": 0, "problems": []}


class DeferredTelemetry:
    """The node's telemetry until `start()` has built the real one (see the module docstring)."""

    def __init__(self, node, build) -> None:
        self.node = node
        self._build = build
        self.inner = None
        self.rec = _NotYet()
        self.deferred_until_step = None

    def task(self, tick: int, now_ns: int) -> None:
        inner = self.inner
        if inner is not None:
            inner.task(tick, now_ns)

    def event(self, code: int, value: float) -> None:
        inner = self.inner
        if inner is not None:
            inner.event(code, value)

    def report_rejects(self) -> None:
        inner = self.inner
        if inner is not None:
            inner.report_rejects()

    def start(self) -> None:
        """Build and start the real telemetry (called once, from a helper thread)."""
        tlm = self._build()
        tlm.start()
        self.rec = tlm.rec
        self.deferred_until_step = self.node.last_step_done
        self.inner = tlm              # last: from now on the loop's calls go to it

    def close(self) -> dict:
        if self.inner is None:
            return {"problems": []}
        out = self.inner.close()
        out["deferred_until_step"] = self.deferred_until_step
        return out
