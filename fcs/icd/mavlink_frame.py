"""MAVLink 2 frame layout and the signed-frame encoder (into one preallocated buffer).

Frame (all little-endian):
  0 magic 0xFD | 1 payload len | 2 incompat_flags | 3 compat_flags | 4 seq | 5 sysid | 6 compid
  7..9 msgid (24 bit) | 10.. payload | CRC (2) | link_id (1) | timestamp (6) | signature (6)
The CRC (fcs.icd.crc_x25) covers bytes 1 .. end of payload, then the message's CRC_EXTRA.
A MAVLink 2 sender strips trailing zero bytes of the payload (at least one byte stays); the
receiver zero-fills them back.
"""
from __future__ import annotations

import struct

from fcs.icd.crc_x25 import x25_crc
from fcs.icd.signing import SigningClock, key_hash, signature

MAGIC_V2 = 0xFD
MAGIC_V1 = 0xFE
HEADER_LEN = 10
PAYLOAD_OFFSET = HEADER_LEN
CRC_LEN = 2
SIGNATURE_BLOCK_LEN = 13  # link_id (1) + timestamp (6) + signature (6)
IFLAG_SIGNED = 0x01
MAX_PAYLOAD_LEN = 255
MAX_FRAME_LEN = HEADER_LEN + MAX_PAYLOAD_LEN + CRC_LEN + SIGNATURE_BLOCK_LEN  # 280 bytes

HEADER = struct.Struct("<BBBBBBBHB")  # magic, len, iflags, cflags, seq, sysid, compid, msgid lo16, hi8
CRC = struct.Struct("<H")
SIGN_TS = struct.Struct("<BIH")       # link_id, timestamp low 32 bits, timestamp high 16 bits


def check_id(name: str, value: int) -> int:
    """A system / component / link id must be 0..255 (ValueError otherwise)."""
    if not isinstance(value, int) or not 0 <= value <= 255:
        raise ValueError(f"{name} must be an int in 0..255, got {value!r}")
    return value


class FrameEncoder:
    """Builds signed MAVLink 2 frames in one reusable buffer.

    A message packer writes the full payload into `buf` at PAYLOAD_OFFSET and calls
    `finish(msgid, crc_extra, payload_len)`, which returns a memoryview of the finished frame.
    The view is valid until the next finish() (send or copy it first).
    """

    __slots__ = ("buf", "_mv", "_key", "system_id", "component_id", "link_id", "clock",
                 "_seq", "frames_out")

    def __init__(self, secret_key: bytes, system_id: int, component_id: int, link_id: int = 0,
                 clock: SigningClock | None = None) -> None:
        self.buf = bytearray(MAX_FRAME_LEN + 8)
        self._mv = memoryview(self.buf)
        self._key = key_hash(secret_key)
        self.system_id = check_id("system_id", system_id)
        self.component_id = check_id("component_id", component_id)
        self.link_id = check_id("link_id", link_id)
        self.clock = clock if clock is not None else SigningClock()
        self._seq = 0
        self.frames_out = 0

    def finish(self, msgid: int, crc_extra: int, payload_len: int) -> memoryview:
        """Header, zero-truncation, CRC and signature around the payload already in buf."""
        buf = self.buf
        end = PAYLOAD_OFFSET + payload_len
        plen = len(buf[PAYLOAD_OFFSET:end].rstrip(b"\x00"))
        if plen == 0:
            plen = 1
        end = PAYLOAD_OFFSET + plen
        HEADER.pack_into(buf, 0, MAGIC_V2, plen, IFLAG_SIGNED, 0, self._seq, self.system_id,
                         self.component_id, msgid & 0xFFFF, msgid >> 16)
        self._seq = (self._seq + 1) & 0xFF
        CRC.pack_into(buf, end, x25_crc(buf[1:end], crc_extra))
        end += CRC_LEN
        ts = self.clock.next_send()
        SIGN_TS.pack_into(buf, end, self.link_id, ts & 0xFFFFFFFF, ts >> 32)
        end += 7
        buf[end:end + 6] = signature(self._key, self._mv[:end])
        self.frames_out += 1
        return self._mv[:end + 6]

    def encode_raw(self, msgid: int, crc_extra: int, payload: bytes) -> memoryview:
        """Signed frame around arbitrary payload bytes (fault injection, tests; not the hot path)."""
        if len(payload) > MAX_PAYLOAD_LEN or not 0 <= msgid < (1 << 24):
            raise ValueError("payload must be at most 255 bytes and msgid 24-bit")
        self.buf[PAYLOAD_OFFSET:PAYLOAD_OFFSET + len(payload)] = payload
        return self.finish(msgid, crc_extra, len(payload))
