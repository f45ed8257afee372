"""Telemetry log (.tlog) of the MAVLink traffic, written off the hot path.

Format (what pymavlink's mavlogfile reads and what QGroundControl / MAVProxy write): a sequence
of records, each an 8-byte big-endian timestamp [us since the Unix epoch] followed by one raw
MAVLink frame. Read it back with `hsv tlog RUN_DIR`, or after `hsv dialect install` with any stock
tool / mavutil.mavlink_connection(path, dialect="hsv") (in-process: register_with_mavutil() first)

Hot path: `append(frame)` copies the timestamp and the frame into a preallocated byte ring and
returns; it never blocks and never touches the file (only a record that wraps around the end
of the ring, once per ring length, goes through a temporary bytes object). If the ring
is full the frame is dropped and counted in `frames_dropped`. A background thread moves whole
records from the ring to the file with unbuffered os.write calls at least every
flush_period_s (default 0.1 s), so a SIGKILLed process leaves a readable file that ends on a
record boundary and lacks at most the last flush period. close() writes the rest and fsyncs.
The file is mode 0600 (it holds the link's signed traffic) and is never written through a symlink
or into a file of another owner (fcs.runtime.process.files.open_for_writing).

One producer thread only (the loop that sends and receives); the GIL orders the ring writes
before the published head index.
"""
from __future__ import annotations

import os
import struct
import threading
import time
from pathlib import Path

from fcs.runtime.process.files import PRIVATE_MODE, open_for_writing

_TS = struct.Struct(">Q")
TS_LEN = 8


class TlogWriter:
    """Background .tlog writer fed from a preallocated ring of capacity_bytes."""

    def __init__(self, path: str | os.PathLike, capacity_bytes: int = 1 << 20,
                 flush_period_s: float = 0.1) -> None:
        if capacity_bytes < 4096:
            raise ValueError("capacity_bytes must be at least 4096")
        if not 0.0 < flush_period_s <= 0.2:
            raise ValueError("flush_period_s must be in (0, 0.2] so a killed run loses little")
        self.path = Path(path)
        self._fd = open_for_writing(self.path, PRIVATE_MODE)
        self._ring = bytearray(capacity_bytes)
        self._cap = capacity_bytes
        self._head = 0   # total bytes ever appended (producer-owned)
        self._tail = 0   # total bytes ever written to the file (consumer-owned)
        self._period = flush_period_s
        self._stop = threading.Event()
        self._closed = False
        self.frames_appended = 0
        self.frames_dropped = 0
        self.bytes_written = 0
        self.write_errors = 0
        self._thread = threading.Thread(target=self._run, name="tlog-writer", daemon=True)
        self._thread.start()

    def append(self, frame, t_us: int = -1) -> bool:
        """Queue one frame with timestamp t_us [us since the Unix epoch; default: now].
        Returns False (and counts it) if the ring is full."""
        n = len(frame)
        rec = TS_LEN + n
        head = self._head
        if self._closed or rec > self._cap - (head - self._tail):
            self.frames_dropped += 1
            return False
        if t_us < 0:
            t_us = time.time_ns() // 1000
        cap = self._cap
        ring = self._ring
        pos = head % cap
        if pos + rec <= cap:
            _TS.pack_into(ring, pos, t_us)
            ring[pos + TS_LEN:pos + rec] = frame
        else:  # the record wraps around the end of the ring
            rec_bytes = _TS.pack(t_us) + bytes(frame)
            first = cap - pos
            ring[pos:cap] = rec_bytes[:first]
            ring[0:rec - first] = rec_bytes[first:]
        self._head = head + rec  # publish after the bytes are in place
        self.frames_appended += 1
        return True

    def _drain(self) -> None:
        head = self._head
        tail = self._tail
        if head == tail:
            return
        cap = self._cap
        a, b = tail % cap, head % cap
        if a < b:
            chunk = bytes(self._ring[a:b])
        else:
            chunk = bytes(self._ring[a:cap]) + bytes(self._ring[0:b])
        view = memoryview(chunk)
        try:
            while view:
                k = os.write(self._fd, view)
                view = view[k:]
                self.bytes_written += k
        except OSError:
            self.write_errors += 1  # disk full etc.: this chunk is lost, the loop goes on
        self._tail = head

    def _run(self) -> None:
        while not self._stop.wait(self._period):
            self._drain()
        self._drain()

    def close(self) -> None:
        """Stop the thread, write everything queued, fsync and close (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._thread.join()
        self._drain()
        try:
            os.fsync(self._fd)
        except OSError:
            self.write_errors += 1
        os.close(self._fd)

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
