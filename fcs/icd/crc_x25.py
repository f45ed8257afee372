"""MAVLink's frame checksum, CRC-16/MCRF4XX ("X.25" in the MAVLink docs), computed in C.

MCRF4XX is the bit-reflected form of CRC-16 with polynomial 0x1021 and initial value 0xFFFF.
`binascii.crc_hqx` computes the non-reflected form with the same polynomial. For any data,
reflected_crc(data) == reverse16(crc_hqx(reverse_bits_of_each_byte(data), reverse16(init))),
and reverse16(0xFFFF) == 0xFFFF, so one `bytes.translate` and one `crc_hqx` give the MAVLink
checksum without a per-byte Python loop (about 0.5 us for a 60-byte frame instead of ~10 us).
Checked against pymavlink's own x25crc in tests/fcs/icd/test_crc_signing.py.
"""
from __future__ import annotations

from binascii import crc_hqx

_REV8 = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))  # bit-reversal of one byte
_REV8_SINGLE = tuple(bytes((_REV8[i],)) for i in range(256))  # reversed byte i as a 1-byte bytes


def x25_crc(data: bytes | bytearray | memoryview, crc_extra: int | None = None) -> int:
    """MAVLink checksum of `data` (frame bytes after the magic byte), then crc_extra if given."""
    if type(data) is memoryview:
        data = data.tobytes()
    r = crc_hqx(data.translate(_REV8), 0xFFFF)
    if crc_extra is not None:
        r = crc_hqx(_REV8_SINGLE[crc_extra], r)
    return (_REV8[r & 0xFF] << 8) | _REV8[r >> 8]
