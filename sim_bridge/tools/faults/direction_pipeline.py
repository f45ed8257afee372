"""Fault pipeline for one direction of the link (socket-free, clock passed in as ints).

Stages per received datagram, in order:
  size check (> max_datagram_bytes: rejected_oversize) -> no peer yet (dropped_no_peer)
  -> outage window (dropped_outage) -> loss (dropped_loss) -> queue full (dropped_queue_full)
  -> corrupt (in place) -> dup (marked to be sent twice) -> delay queue (due = arrival +
  delay_ms + U[0, jitter_ms), never earlier than the previous datagram's due time)
  -> at release: reorder (held back until the next datagram has been sent, or at most
  reorder_hold_ms) -> send.

Determinism: every received datagram consumes exactly ``DRAWS_PER_DATAGRAM`` uniforms from the
direction's ``numpy.random.Generator``, whatever happens to it, so the random decisions for the
n-th datagram depend only on (seed, direction, n). Only the outage window (arrival time) and the
reorder hold bound are time-dependent.

Counters (plain ints, in ``DirectionPipeline.stats``): see ``COUNTER_NAMES``. ``forwarded`` counts datagrams actually sent, each
duplicate copy included. When nothing is pending:
  received + duplicated == forwarded + send_errors + dropped_* + rejected_oversize.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from sim_bridge.tools.faults.datagram_ring import DatagramRing
from sim_bridge.tools.faults.spec import DIRECTIONS, LinkFaults

COUNTER_NAMES = (
    "received", "forwarded", "dropped_loss", "dropped_outage", "duplicated", "reordered",
    "corrupted", "delayed",
    "corrupted_truncated", "reorder_timeouts", "dropped_queue_full", "dropped_no_peer",
    "rejected_oversize", "send_errors", "peer_unreachable",
)

DRAWS_PER_DATAGRAM = 10
_U_LOSS, _U_CORRUPT, _U_CORRUPT_MODE, _U_CORRUPT_AMOUNT = 0, 1, 2, 3
_U_BIT0, _U_BIT1, _U_BIT2, _U_DUP, _U_REORDER, _U_JITTER = 4, 5, 6, 7, 8, 9
_DRAW_BLOCK_DATAGRAMS = 256
TRUNCATE_SHARE = 0.25  # share of corruptions that truncate instead of flipping bits
MAX_FLIPPED_BITS = 3

Sender = Callable[[memoryview], object]


def direction_rng(seed: int, direction: str) -> np.random.Generator:
    """Independent, reproducible generator for ``direction`` ("up" or "down") under ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(DIRECTIONS.index(direction),)))


class DirectionStats:
    """The counters of one direction (plain ints, named as in ``COUNTER_NAMES``).

    received: datagrams read from the socket (every one, even rejected); forwarded: sent on,
    each duplicate copy included; duplicated: marked to be sent twice; reordered: sent after
    their successor; corrupted: bit-flipped or truncated (corrupted_truncated: the truncated
    ones); delayed: given a release time later than arrival; reorder_timeouts: held datagrams
    released alone after reorder_hold_ms; dropped_no_peer: destination not known yet (fcs
    address not learned); rejected_oversize: longer than max_datagram_bytes; send_errors:
    send() raised OSError; peer_unreachable: ICMP port-unreachable reported for this
    destination (counted by the proxy); dropped_*: the stage that dropped it.
    """

    __slots__ = COUNTER_NAMES

    def __init__(self) -> None:
        for name in COUNTER_NAMES:
            setattr(self, name, 0)

    def as_dict(self) -> dict[str, int]:
        return {name: getattr(self, name) for name in COUNTER_NAMES}


class _DrawBlock:
    """Uniform draws taken from the generator a block of datagrams at a time."""

    __slots__ = ("_rng", "values", "_base")

    def __init__(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self.values = np.empty(_DRAW_BLOCK_DATAGRAMS * DRAWS_PER_DATAGRAM, dtype=np.float64)
        self._base = len(self.values)  # forces a refill on the first datagram

    def next_datagram(self) -> int:
        """Index of the next datagram's ``DRAWS_PER_DATAGRAM`` uniforms in ``values``."""
        base = self._base
        if base >= len(self.values):
            self._rng.random(out=self.values)
            base = 0
        self._base = base + DRAWS_PER_DATAGRAM
        return base


class _OutageWindows:
    """Outage windows (start_s, length_s), merged into sorted [start_ns, end_ns) lists."""

    __slots__ = ("_starts", "_ends", "_index")

    def __init__(self, outages: tuple[tuple[float, float], ...]) -> None:
        starts: list[int] = []
        ends: list[int] = []
        for start_s, length_s in sorted(outages):
            start_ns = round(start_s * 1e9)
            end_ns = round((start_s + length_s) * 1e9)
            if ends and start_ns <= ends[-1]:
                ends[-1] = max(ends[-1], end_ns)
            else:
                starts.append(start_ns)
                ends.append(end_ns)
        self._starts, self._ends, self._index = starts, ends, 0

    def __bool__(self) -> bool:
        return bool(self._ends)

    def contains(self, since_origin_ns: int) -> bool:
        """True inside a window; time only moves forward: passed windows are skipped for good."""
        ends = self._ends
        i = self._index
        while i < len(ends) and since_origin_ns >= ends[i]:
            i += 1
        self._index = i
        return i < len(ends) and since_origin_ns >= self._starts[i]


class _ReorderHold:
    """The one datagram held back to be sent after its successor (a copy in its own buffer)."""

    __slots__ = ("_view", "held", "_length", "copies", "deadline_ns")

    def __init__(self, max_datagram_bytes: int) -> None:
        self._view = memoryview(bytearray(max_datagram_bytes))
        self.held = False
        self._length = 0
        self.copies = 1
        self.deadline_ns = 0

    def hold(self, datagram: memoryview, copies: int, deadline_ns: int) -> None:
        self._view[:len(datagram)] = datagram
        self._length = len(datagram)
        self.copies = copies
        self.deadline_ns = deadline_ns
        self.held = True

    def take(self) -> memoryview:
        """The held datagram (valid until the next ``hold``); the hold is empty afterwards."""
        self.held = False
        return self._view[:self._length]


class DirectionPipeline:
    """Applies one direction's ``LinkFaults`` to datagrams received into its ring."""

    def __init__(
        self,
        faults: LinkFaults,
        rng: np.random.Generator,
        *,
        queue_capacity: int = 2048,
        max_datagram_bytes: int = 2048,
        send: Sender | None = None,
    ) -> None:
        if max_datagram_bytes < 1:
            raise ValueError(f"max_datagram_bytes must be >= 1, got {max_datagram_bytes}")
        self.faults = faults
        self.max_datagram_bytes = max_datagram_bytes
        self.stats = DirectionStats()
        # +1 byte so a datagram longer than the limit is detectable (recv fills the whole slot).
        self._ring = DatagramRing(queue_capacity, max_datagram_bytes + 1)
        self._draws = _DrawBlock(rng)
        self._send = send
        self._loss = faults.loss
        self._dup = faults.dup
        self._reorder = faults.reorder
        self._corrupt = faults.corrupt
        self._delay_ns = round(faults.delay_ms * 1e6)
        self._jitter_ns = round(faults.jitter_ms * 1e6)
        self._hold_ns = round(faults.reorder_hold_ms * 1e6)
        self._outages = _OutageWindows(faults.outages)
        self._last_due_ns = -(2**62)
        self._hold = _ReorderHold(max_datagram_bytes)
        self.pending_copies = 0  # copies queued or held, not yet sent

    # ----------------------------------------------------------------- ingress
    def set_sender(self, send: Sender | None) -> None:
        """Set (or clear) the function that sends one datagram to this direction's destination."""
        self._send = send

    def rx_buffer(self) -> memoryview:
        """Buffer to receive the next datagram into (max_datagram_bytes + 1 bytes)."""
        return self._ring.tail_view()

    def on_datagram(self, nbytes: int, now_ns: int, since_origin_ns: int) -> None:
        """Apply ingress faults to the ``nbytes`` just received into ``rx_buffer()``."""
        stats = self.stats
        stats.received += 1
        base = self._draws.next_datagram()
        draws = self._draws.values
        if nbytes > self.max_datagram_bytes:
            stats.rejected_oversize += 1
            return
        if self._send is None:
            stats.dropped_no_peer += 1
            return
        if self._outages and self._outages.contains(since_origin_ns):
            stats.dropped_outage += 1
            return
        if draws.item(base + _U_LOSS) < self._loss:
            stats.dropped_loss += 1
            return
        ring = self._ring
        if ring.count >= ring.capacity:
            stats.dropped_queue_full += 1
            return
        length = nbytes
        if draws.item(base + _U_CORRUPT) < self._corrupt and nbytes > 0:
            length = self._apply_corruption(ring.buffers[ring.tail], nbytes, base)
            stats.corrupted += 1
        copies = 1
        if draws.item(base + _U_DUP) < self._dup:
            copies = 2
            stats.duplicated += 1
        hold = draws.item(base + _U_REORDER) < self._reorder
        due_ns = now_ns + self._delay_ns
        if self._jitter_ns:
            due_ns += int(self._jitter_ns * draws.item(base + _U_JITTER))
        if due_ns < self._last_due_ns:
            due_ns = self._last_due_ns  # order-preserving jitter
        self._last_due_ns = due_ns
        if due_ns > now_ns:
            stats.delayed += 1
        ring.push(length, due_ns, copies, hold)
        self.pending_copies += copies

    def _apply_corruption(self, buffer: bytearray, nbytes: int, base: int) -> int:
        """Flip 1-3 distinct bits or truncate (>= 1 byte kept); return the new length."""
        draws = self._draws.values
        amount = draws.item(base + _U_CORRUPT_AMOUNT)
        if nbytes >= 2 and draws.item(base + _U_CORRUPT_MODE) < TRUNCATE_SHARE:
            self.stats.corrupted_truncated += 1
            return 1 + int(amount * (nbytes - 1))
        total_bits = nbytes * 8
        flips = 1 + int(amount * MAX_FLIPPED_BITS)
        p0 = int(draws.item(base + _U_BIT0) * total_bits)
        buffer[p0 >> 3] ^= 1 << (p0 & 7)
        if flips >= 2:
            p1 = int(draws.item(base + _U_BIT1) * total_bits)
            while p1 == p0:
                p1 = (p1 + 1) % total_bits
            buffer[p1 >> 3] ^= 1 << (p1 & 7)
            if flips >= 3:
                p2 = int(draws.item(base + _U_BIT2) * total_bits)
                while p2 == p0 or p2 == p1:
                    p2 = (p2 + 1) % total_bits
                buffer[p2 >> 3] ^= 1 << (p2 & 7)
        return nbytes

    # ------------------------------------------------------------------ egress
    def next_deadline_ns(self) -> int | None:
        """Earliest clock time (ns) at which ``release_due`` has work, or None if idle."""
        ring = self._ring
        deadline = ring.due_ns[ring.head] if ring.count else None
        hold = self._hold
        if hold.held and (deadline is None or hold.deadline_ns < deadline):
            deadline = hold.deadline_ns
        return deadline

    def release_due(self, now_ns: int) -> None:
        """Send every datagram whose release time is <= ``now_ns``, applying reorder."""
        ring = self._ring
        hold = self._hold
        while ring.count:
            h = ring.head
            due_ns = ring.due_ns[h]
            if due_ns > now_ns:
                break
            if hold.held and hold.deadline_ns < due_ns:
                self._release_held(timed_out=True)
            datagram = ring.views[h][:ring.length[h]]
            if ring.reorder[h] and not hold.held:
                hold.hold(datagram, ring.copies[h], due_ns + self._hold_ns)
                ring.pop()
                continue
            self._emit(datagram, ring.copies[h])
            ring.pop()
            if hold.held:
                self._release_held(timed_out=False)
        if hold.held and hold.deadline_ns <= now_ns:
            self._release_held(timed_out=True)

    def _release_held(self, timed_out: bool) -> None:
        if timed_out:
            self.stats.reorder_timeouts += 1
        else:
            self.stats.reordered += 1
        copies = self._hold.copies
        self._emit(self._hold.take(), copies)

    def _emit(self, datagram: memoryview, copies: int) -> None:
        send = self._send
        stats = self.stats
        while copies:
            copies -= 1
            self.pending_copies -= 1
            try:
                send(datagram)
                stats.forwarded += 1
            except OSError:
                stats.send_errors += 1

    # ------------------------------------------------------------------- stats
    @property
    def queued(self) -> int:
        """Datagrams waiting in the delay queue or the reorder hold."""
        return self._ring.count + (1 if self._hold.held else 0)

    def counters(self) -> dict[str, int]:
        """Snapshot of all counters plus ``queued`` and ``pending_copies``."""
        snapshot = self.stats.as_dict()
        snapshot["queued"] = self.queued
        snapshot["pending_copies"] = self.pending_copies
        return snapshot
