"""Deliberately damaged frames, for fault-injection runs and for the link's own tests.

Each function takes a finished signed MAVLink 2 frame (bytes) and returns a new datagram with
one specific defect, so a test or a fault-injecting plant can produce every reject reason of
fcs.icd.reasons on purpose. (Defects that need a valid signature, like NaN payloads or wrong
system ids, are made with a LinkEncoder of the wrong identity or FrameEncoder.encode_raw.)
"""
from __future__ import annotations

from fcs.icd.crc_x25 import x25_crc
from fcs.icd.mavlink_frame import CRC_LEN, HEADER_LEN, IFLAG_SIGNED, SIGNATURE_BLOCK_LEN


def _fix_crc(frame: bytearray, crc_extra: int) -> None:
    end = HEADER_LEN + frame[1]
    crc = x25_crc(bytes(frame[1:end]), crc_extra)
    frame[end] = crc & 0xFF
    frame[end + 1] = crc >> 8


def flip_bit(frame: bytes, bit: int) -> bytes:
    """The frame with bit number `bit` (0 = LSB of byte 0) inverted."""
    out = bytearray(frame)
    out[bit >> 3] ^= 1 << (bit & 7)
    return bytes(out)


def tamper_payload(frame: bytes, index: int, value: int, crc_extra: int) -> bytes:
    """Payload byte `index` set to `value` with a *recomputed* CRC: only the signature can tell."""
    out = bytearray(frame)
    out[HEADER_LEN + index] = value
    _fix_crc(out, crc_extra)
    return bytes(out)


def strip_signature(frame: bytes, crc_extra: int) -> bytes:
    """The same message as a valid *unsigned* MAVLink 2 frame (flag cleared, CRC recomputed)."""
    out = bytearray(frame)
    if out[2] & IFLAG_SIGNED:
        out[2] &= ~IFLAG_SIGNED
        del out[HEADER_LEN + out[1] + CRC_LEN:HEADER_LEN + out[1] + CRC_LEN + SIGNATURE_BLOCK_LEN]
    _fix_crc(out, crc_extra)
    return bytes(out)


def set_header_byte(frame: bytes, index: int, value: int, crc_extra: int | None = None) -> bytes:
    """Header byte `index` (0..9) set to `value`; the CRC is recomputed if crc_extra is given."""
    out = bytearray(frame)
    out[index] = value
    if crc_extra is not None:
        _fix_crc(out, crc_extra)
    return bytes(out)
