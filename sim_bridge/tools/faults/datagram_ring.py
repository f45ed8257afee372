"""Fixed-capacity FIFO of datagrams in preallocated slots (no allocation per datagram).

The socket receives straight into the tail slot (``tail_view``); ``push`` commits it, ``pop``
frees the head. One spare slot beyond ``capacity`` guarantees there is always a receive buffer,
so a datagram that arrives while the ring is full can still be read (and then dropped, counted).
"""

from __future__ import annotations


class DatagramRing:
    """FIFO of up to ``capacity`` datagrams of up to ``slot_bytes`` bytes each."""

    def __init__(self, capacity: int, slot_bytes: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        if slot_bytes < 1:
            raise ValueError(f"slot_bytes must be >= 1, got {slot_bytes}")
        self.capacity = capacity
        self.slot_bytes = slot_bytes
        slots = capacity + 1
        self._slots = slots
        self.buffers = [bytearray(slot_bytes) for _ in range(slots)]
        self.views = [memoryview(b) for b in self.buffers]
        self.length = [0] * slots  # bytes held in each slot
        self.due_ns = [0] * slots  # release time, clock ns
        self.copies = [1] * slots  # 1, or 2 when duplicated
        self.reorder = [False] * slots  # hold back behind the next datagram
        self.head = 0
        self.tail = 0
        self.count = 0

    def tail_view(self) -> memoryview:
        """Receive buffer for the next datagram (valid until the next ``push``)."""
        return self.views[self.tail]

    def push(self, length: int, due_ns: int, copies: int, reorder: bool) -> None:
        """Commit the tail slot (already filled through ``tail_view``) with its metadata."""
        if self.count >= self.capacity:
            raise OverflowError("DatagramRing is full")
        t = self.tail
        self.length[t] = length
        self.due_ns[t] = due_ns
        self.copies[t] = copies
        self.reorder[t] = reorder
        self.tail = t + 1 if t + 1 < self._slots else 0
        self.count += 1

    def pop(self) -> None:
        """Free the head slot. Its contents stay readable until the tail wraps onto it."""
        if self.count == 0:
            raise IndexError("pop from empty DatagramRing")
        h = self.head
        self.head = h + 1 if h + 1 < self._slots else 0
        self.count -= 1
