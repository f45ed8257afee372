"""Numbered, self-checking probe datagrams and a loopback UDP endpoint to send/collect them.

Used by the fault-proxy tests and the latency probe. Datagram layout (little-endian)::

    seq u64 | t_send_ns u64 | padding (bytes derived from seq) | crc32 u32 of everything before

Any bit flip or truncation makes ``decode_probe`` return None (CRC32 detects every 1-3 bit error
in datagrams of this size; a truncated datagram no longer ends with its CRC).
"""

from __future__ import annotations

import select
import socket
import struct
import time
import zlib
from dataclasses import dataclass

_HEADER = struct.Struct("<QQ")
_CRC = struct.Struct("<I")
MIN_PROBE_BYTES = _HEADER.size + _CRC.size  # 20


def encode_probe(seq: int, t_send_ns: int, size_bytes: int = 64) -> bytes:
    """Probe datagram of exactly ``size_bytes`` (>= 20) carrying ``seq`` and ``t_send_ns``."""
    if size_bytes < MIN_PROBE_BYTES:
        raise ValueError(f"size_bytes must be >= {MIN_PROBE_BYTES}, got {size_bytes}")
    pad_len = size_bytes - MIN_PROBE_BYTES
    pad = bytes((seq * 31 + i) & 0xFF for i in range(pad_len))
    body = _HEADER.pack(seq, t_send_ns) + pad
    return body + _CRC.pack(zlib.crc32(body))


def decode_probe(data: bytes) -> tuple[int, int] | None:
    """``(seq, t_send_ns)`` of an intact probe datagram, or None if damaged."""
    if len(data) < MIN_PROBE_BYTES:
        return None
    body, (crc,) = data[:-_CRC.size], _CRC.unpack_from(data, len(data) - _CRC.size)
    if zlib.crc32(body) != crc:
        return None
    return _HEADER.unpack_from(body)


@dataclass(frozen=True)
class ProbeRecord:
    """One received datagram: raw bytes, decode result (None if damaged), arrival time, source."""

    data: bytes
    decoded: tuple[int, int] | None
    t_recv_ns: int
    source: tuple[str, int]

    @property
    def seq(self) -> int | None:
        return None if self.decoded is None else self.decoded[0]


class ProbeEndpoint:
    """A UDP socket bound to 127.0.0.1 that sends probes and collects whatever arrives."""

    def __init__(self, port: int = 0, buffer_bytes: int = 4 << 20) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, buffer_bytes)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.records: list[ProbeRecord] = []

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    @property
    def addr(self) -> tuple[str, int]:
        return ("127.0.0.1", self.port)

    def send_probe(self, dest: tuple[str, int], seq: int, size_bytes: int = 64, t_send_ns: int | None = None) -> int:
        """Send probe ``seq`` stamped with now (or ``t_send_ns``); return the stamp."""
        stamp = time.monotonic_ns() if t_send_ns is None else t_send_ns
        self.sock.sendto(encode_probe(seq, stamp, size_bytes), dest)
        return stamp

    def send_raw(self, dest: tuple[str, int], data: bytes) -> None:
        self.sock.sendto(data, dest)

    def collect(self, timeout_s: float, until_count: int | None = None, until_seq: int | None = None) -> int:
        """Receive into ``records`` until ``timeout_s`` passes with nothing new, or a stop condition.

        Stops early once ``len(records) >= until_count`` or an intact probe with seq >= ``until_seq``
        has arrived. Returns the number of records added.
        """
        added = 0
        while True:
            if until_count is not None and len(self.records) >= until_count:
                return added
            readable, _, _ = select.select([self.sock], [], [], timeout_s)
            if not readable:
                return added
            while True:
                try:
                    data, source = self.sock.recvfrom(65535)
                except BlockingIOError:
                    break
                record = ProbeRecord(data, decode_probe(data), time.monotonic_ns(), source)
                self.records.append(record)
                added += 1
                if until_seq is not None and record.seq is not None and record.seq >= until_seq:
                    return added

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> "ProbeEndpoint":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def pump_probes(
    sender: ProbeEndpoint,
    sink: ProbeEndpoint,
    dest: tuple[str, int],
    count: int,
    *,
    batch: int = 100,
    size_bytes: int = 64,
    fixed_stamps: bool = False,
    settle_timeout_s: float = 0.5,
    final_quiet_s: float = 0.1,
) -> None:
    """Send probes 0..count-1 to ``dest`` in batches, letting ``sink`` catch up after each batch.

    Flow control: after each batch the sink collects until it sees a seq within 10 of the batch's
    last one (or ``settle_timeout_s`` of silence), so no socket buffer overflows. With
    ``fixed_stamps`` the stamp is ``seq`` instead of the clock (byte-identical traffic across runs).
    Finally collects until ``final_quiet_s`` passes with nothing new.
    """
    for first in range(0, count, batch):
        last = min(first + batch, count) - 1
        for seq in range(first, last + 1):
            sender.send_probe(dest, seq, size_bytes, t_send_ns=seq if fixed_stamps else None)
        sink.collect(settle_timeout_s, until_seq=max(first, last - 10))
    sink.collect(final_quiet_s)
