"""The shared-memory block between a recorder (control process) and its drain process.

One `multiprocessing.shared_memory` block per recorder, created by `TelemetrySegment.create`
in `TelemetryRecorder.start()` and attached by the drain process. Layout (every part 64-byte
aligned; all int64 unless noted):

  header[64 words]  H_* indices below: layout check, parent words, drain-process words
  row ring          ctl[16] | values[cap, 1 + n] f64 | t_sim_ns[cap] | t_wall_ns[cap] | seq[cap]
  event ring x k    ctl[16] | code[ecap] int32 | value[ecap] f64 | t_sim_ns | t_wall_ns | seq

Header words: each has exactly one writer. Parent-owned: H_STOP (1 = drain what is left and
exit), H_LAST_T_SIM_NS (last sample offered to push(), written at close), H_CLOSE_TIMEOUT_MS.
Drain-owned: its counters (rows/events sent, drains, errors, ...), H_HEARTBEAT_NS
(CLOCK_MONOTONIC at the last drain; the clock is system-wide on Linux) and H_CPU_NS (its
process CPU time).

Naming: "fcs_tlm_<creator pid>_<n>_<random>", so a leak is attributable (`/dev/shm/fcs_tlm_*`).
Unlinking: the creator unlinks after the drain process exited; the drain process unlinks when
its parent died (the parent's multiprocessing resource tracker, if still running, may do it
too; whoever comes second is told "already gone" and ignores it). Python 3.11 registers an
ATTACHED block with a resource tracker of its own, which would unlink it when the drain exits
and spawn an extra process: `attach` and `unlink_untracked` bypass that (3.13: track=False).
"""
from __future__ import annotations

import itertools
import os
import secrets
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing import resource_tracker
from multiprocessing.shared_memory import SharedMemory

import numpy as np

from fcs.runtime.telemetry.ring_storage import CTL_WORDS, EventStorage, RowStorage

MAGIC = 0x46435354_4C4D3031   # "FCSTLM01"
VERSION = 1
HEADER_WORDS = 64
NAME_PREFIX = "fcs_tlm_"

# header: layout (written once by the creator)
H_MAGIC, H_VERSION, H_N_CHANNELS, H_ROW_CAP, H_EVENT_CAP, H_EVENT_RINGS, H_SIZE = range(7)
# header: parent-owned (own cache line)
H_STOP, H_LAST_T_SIM_NS, H_CLOSE_TIMEOUT_MS = 8, 9, 10
# header: drain-process-owned
(H_STATE, H_ROWS_SENT, H_EVENTS_SENT, H_DRAINS, H_MAX_DRAIN_NS, H_SEND_ERRORS,
 H_FLUSH_FAILURES, H_UNKNOWN_CODES, H_FORMAT_ERRORS, H_ROWS_TORN, H_EVENTS_TORN,
 H_HEARTBEAT_NS, H_CPU_NS) = range(16, 29)
STATE_STARTING, STATE_RUNNING, STATE_FINISHED = 0, 1, 2
# The drain's counters by name (written by the drain in this order, heartbeat last; read back
# by the recorder's summary).
DRAIN_WORDS = {"rows_sent": H_ROWS_SENT, "events_sent": H_EVENTS_SENT, "drains": H_DRAINS,
               "max_drain_ns": H_MAX_DRAIN_NS, "send_errors": H_SEND_ERRORS,
               "flush_failures": H_FLUSH_FAILURES, "unknown_codes": H_UNKNOWN_CODES,
               "format_errors": H_FORMAT_ERRORS, "rows_torn": H_ROWS_TORN,
               "events_torn": H_EVENTS_TORN, "cpu_ns": H_CPU_NS, "heartbeat_ns": H_HEARTBEAT_NS}

_ALIGN = 64
_counter = itertools.count()


class SegmentError(RuntimeError):
    """The block cannot be created or does not hold what the attaching side expects."""


def _align(n: int) -> int:
    return (n + _ALIGN - 1) // _ALIGN * _ALIGN


@dataclass(frozen=True)
class SegmentLayout:
    """Sizes and byte offsets of every array (both sides compute the same from 4 numbers)."""

    n_channels: int
    row_capacity: int
    event_capacity: int
    n_event_rings: int

    def offsets(self) -> tuple[dict[str, int], list[dict[str, int]], int]:
        """(row ring offsets, [event ring offsets], total size) in bytes."""
        pos = _align(HEADER_WORDS * 8)
        cap, ecap, width = self.row_capacity, self.event_capacity, 1 + self.n_channels
        rows = {}
        for name, nbytes in (("ctl", CTL_WORDS * 8), ("values", cap * width * 8),
                             ("t_sim_ns", cap * 8), ("t_wall_ns", cap * 8), ("seq", cap * 8)):
            rows[name] = pos
            pos = _align(pos + nbytes)
        events = []
        for _ in range(self.n_event_rings):
            ring = {}
            for name, nbytes in (("ctl", CTL_WORDS * 8), ("code", ecap * 4), ("value", ecap * 8),
                                 ("t_sim_ns", ecap * 8), ("t_wall_ns", ecap * 8),
                                 ("seq", ecap * 8)):
                ring[name] = pos
                pos = _align(pos + nbytes)
            events.append(ring)
        return rows, events, pos


@contextmanager
def _untracked():
    """Keep this process's resource tracker out of an attach/unlink (Python < 3.13)."""
    register, unregister = resource_tracker.register, resource_tracker.unregister
    resource_tracker.register = resource_tracker.unregister = lambda name, rtype: None
    try:
        yield
    finally:
        resource_tracker.register, resource_tracker.unregister = register, unregister


def segment_prefix(pid: int | None = None) -> str:
    """Name prefix of the blocks created by process `pid` (default: this one)."""
    return f"{NAME_PREFIX}{os.getpid() if pid is None else pid}_"


class TelemetrySegment:
    """A created or attached block with numpy views of its rings (see module docstring)."""

    def __init__(self, shm: SharedMemory, layout: SegmentLayout, owner: bool) -> None:
        self._shm = shm
        self.layout = layout
        self.owner = owner
        self._closed = False
        self._tracked = owner          # registered with this process's resource tracker
        self.name = shm.name.lstrip("/")
        buf = shm.buf
        rows, events, _ = layout.offsets()
        self._views: list[memoryview] = []
        self.header = self._words(0, HEADER_WORDS)
        cap, ecap = layout.row_capacity, layout.event_capacity
        self.rows = RowStorage(
            ctl=self._words(rows["ctl"], CTL_WORDS),
            values=np.ndarray((cap, 1 + layout.n_channels), np.float64, buf, rows["values"]),
            t_sim_ns=np.ndarray(cap, np.int64, buf, rows["t_sim_ns"]),
            t_wall_ns=np.ndarray(cap, np.int64, buf, rows["t_wall_ns"]),
            seq=np.ndarray(cap, np.int64, buf, rows["seq"]))
        self.events = [EventStorage(
            ctl=self._words(ev["ctl"], CTL_WORDS),
            code=np.ndarray(ecap, np.int32, buf, ev["code"]),
            value=np.ndarray(ecap, np.float64, buf, ev["value"]),
            t_sim_ns=np.ndarray(ecap, np.int64, buf, ev["t_sim_ns"]),
            t_wall_ns=np.ndarray(ecap, np.int64, buf, ev["t_wall_ns"]),
            seq=np.ndarray(ecap, np.int64, buf, ev["seq"])) for ev in events]

    def _words(self, offset: int, n: int) -> memoryview:
        words = self._shm.buf[offset:offset + 8 * n].cast("q")
        self._views.append(words)
        return words

    @classmethod
    def create(cls, layout: SegmentLayout) -> "TelemetrySegment":
        """A new zero-filled block for `layout` (registered with the resource tracker)."""
        size = layout.offsets()[2]
        name = f"{segment_prefix()}{next(_counter)}_{secrets.token_hex(3)}"
        try:
            shm = SharedMemory(name=name, create=True, size=size)
        except OSError as exc:
            raise SegmentError(f"cannot create shared memory {name} ({size} bytes): {exc}") from exc
        seg = cls(shm, layout, owner=True)
        h = seg.header
        h[H_N_CHANNELS], h[H_ROW_CAP], h[H_EVENT_CAP] = (layout.n_channels, layout.row_capacity,
                                                         layout.event_capacity)
        h[H_EVENT_RINGS], h[H_SIZE], h[H_VERSION] = layout.n_event_rings, size, VERSION
        h[H_MAGIC] = MAGIC
        return seg

    @classmethod
    def attach(cls, name: str, layout: SegmentLayout) -> "TelemetrySegment":
        """Open the block `name` made by the parent; SegmentError if its layout differs."""
        try:
            with _untracked():
                shm = SharedMemory(name=name, create=False)
        except OSError as exc:
            raise SegmentError(f"cannot open shared memory {name}: {exc}") from exc
        size = layout.offsets()[2]
        if shm.size < size:
            shm.close()
            raise SegmentError(f"shared memory {name} has {shm.size} bytes, expected {size}")
        seg = cls(shm, layout, owner=False)
        h = seg.header
        found = (h[H_MAGIC], h[H_VERSION], h[H_N_CHANNELS], h[H_ROW_CAP], h[H_EVENT_CAP],
                 h[H_EVENT_RINGS], h[H_SIZE])
        expected = (MAGIC, VERSION, layout.n_channels, layout.row_capacity,
                    layout.event_capacity, layout.n_event_rings, size)
        if found != expected:
            seg.close()
            raise SegmentError(f"shared memory {name} holds layout {found}, expected {expected}")
        return seg

    def close(self) -> bool:
        """Unmap, once every ring left the block (`TelemetryRing.bind`); False if still in use.

        Views are dropped, never force-released: a producer thread still inside push() on the
        old views keeps a valid mapping (the unmap is refused while any view exists).
        """
        if self._closed:
            return True
        self.rows = None
        self.events = []
        self.header = None
        self._views = []
        try:
            self._shm.close()
        except BufferError:  # a view is still referenced somewhere: unmapped when it goes
            return False
        self._closed = True
        return True

    def unlink(self) -> bool:
        """Remove the name from /dev/shm; False if it was already gone. Mappings stay valid."""
        if not self.owner:
            return unlink_untracked(self.name)
        if not self._tracked:
            return False
        self._tracked = False
        try:
            self._shm.unlink()  # also tells this process's resource tracker
            return True
        except FileNotFoundError:  # the drain process removed it: stop tracking it
            resource_tracker.unregister(f"/{self.name}", "shared_memory")
            return False


def unlink_untracked(name: str) -> bool:
    """Unlink block `name` made by another process; False if it was already gone."""
    try:
        with _untracked():
            SharedMemory(name=name, create=False).unlink()
        return True
    except FileNotFoundError:
        return False
