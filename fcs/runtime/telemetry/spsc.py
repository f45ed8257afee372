"""What both telemetry rings share: the index words, the producer's shadows, the stamp guard.

`TelemetryRing` (rows) and `EventLogRing` (events) differ only in their slots. The rest is this
base: the control words of their storage (`ring_storage`: HEAD, DROPPED, REJECTED written by
the producer, TAIL by the consumer), the producer's Python-int shadows of HEAD and of the
last TAIL it saw, and the consumer's per-slot stamp check. The memory-ordering argument is in
`fcs.runtime.telemetry.ring`.

A subclass checks and binds its slot arrays (`_check_fits`, `_bind_slots`), makes its own
process-local storage (`_private_storage`) and writes its `push` and `drain` with the helpers
here: the producer's common path reads only the shadows; `_full` (when the ring seems full)
and `_reject` (a malformed entry) are off it; `_stamp_wrong` decides about a consumer row
whose stamp is wrong.
"""
from __future__ import annotations

from fcs.runtime.telemetry.ring_storage import (C_DROPPED, C_HEAD, C_REJECTED, C_TAIL,
                                                copy_storage, int64_words, round_up_pow2)


class SpscRing:
    """Index state of a single-producer / single-consumer ring over a storage object.

    capacity is rounded up to a power of two; storage None = process-local arrays.
    """

    def __init__(self, capacity: int, storage=None) -> None:
        self.capacity = round_up_pow2(int(capacity))
        self._mask = self.capacity - 1
        self._storage = None
        self._suspect = -1   # consumer: entry whose stamp was wrong at the previous drain
        self.torn = 0        # consumer: entries skipped because their stamp stayed wrong
        self.bind(storage if storage is not None else self._private_storage(), copy=False)

    # ---- storage (not hot path) ----------------------------------------------------------

    def _check_fits(self, storage) -> None:
        """Raise ValueError if `storage` does not have this ring's shape."""
        raise NotImplementedError

    def _bind_slots(self, storage) -> None:
        """Take the slot arrays (and any views of them) from `storage`."""
        raise NotImplementedError

    def _private_storage(self):
        """Fresh process-local storage of this ring's shape."""
        raise NotImplementedError

    def bind(self, storage, copy: bool = True) -> None:
        """Move the ring onto `storage` (copying slots and counters if copy); not hot path."""
        self._check_fits(storage)
        if copy and self._storage is not None:
            copy_storage(self._storage, storage)
        self._bind_slots(storage)
        self._seq = storage.seq
        self._seq_words = int64_words(storage.seq)   # stamp stores via memoryview: cheaper
        ctl = storage.ctl
        self._ctl = ctl
        self._head = ctl[C_HEAD]          # producer shadow of HEAD
        self._tail_seen = ctl[C_TAIL]     # producer's last look at TAIL
        self.dropped = ctl[C_DROPPED]     # producer-owned: refused because the ring was full
        self.rejected = ctl[C_REJECTED]   # producer-owned: refused because malformed
        self._storage = storage

    def detach(self, copy: bool = True) -> None:
        """Move the ring onto fresh process-local storage (e.g. off a block to be unmapped)."""
        self.bind(self._private_storage(), copy=copy)

    # ---- producer, off its common path ---------------------------------------------------

    def _full(self, head: int) -> bool:
        """The ring seems full: look at TAIL; True (and the drop counted) if it really is."""
        self._tail_seen = self._ctl[C_TAIL]
        if head - self._tail_seen >= self.capacity:
            self.dropped += 1
            self._ctl[C_DROPPED] = self.dropped
            return True
        return False

    def _reject(self) -> bool:
        """Count a malformed entry; returns False (push's answer)."""
        self.rejected += 1
        self._ctl[C_REJECTED] = self.rejected
        return False

    @property
    def pushed(self) -> int:
        """Entries accepted since construction (producer's count)."""
        return self._head

    # ---- either side ---------------------------------------------------------------------

    def pending(self) -> int:
        """Entries published but not yet drained (a snapshot of the shared words)."""
        return self._ctl[C_HEAD] - self._ctl[C_TAIL]

    def counts(self) -> tuple[int, int, int]:
        """(published, dropped, rejected) as the shared words say (for the consumer side)."""
        ctl = self._ctl
        return ctl[C_HEAD], ctl[C_DROPPED], ctl[C_REJECTED]

    # ---- consumer ------------------------------------------------------------------------

    def _stamp_wrong(self, entry: int) -> int:
        """Entry number `entry` has a wrong stamp. 1 if it had one at the previous drain too:
        given up (counted in `torn`), the caller consumes it; else 0: left for the next drain."""
        if entry == self._suspect:
            self.torn += 1
            self._suspect = -1
            return 1
        self._suspect = entry
        return 0
