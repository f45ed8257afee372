"""MAVLink 2 message signing: the local signing timestamp and the 48-bit signature.

Per the MAVLink 2 signing spec (mavlink.io/en/guide/message_signing.html):
  signature = first 6 bytes of SHA-256(secret_key + header + payload + CRC + link_id + timestamp)
where header starts at the magic byte, and timestamp is 48 bits in 10 us units since
2015-01-01 00:00:00 UTC, little-endian. Each sender's timestamps strictly increase; a receiver
keeps the last timestamp of every stream (sysid, compid, link_id) and drops anything not newer.

The local timestamp (`SigningClock`) is max(wall clock, last timestamp sent + 1, newest
timestamp accepted from a peer), as the spec asks. It only ever feeds the signature block and
the replay check, never a decoded value, so it cannot make two lockstep runs differ in state.
Inject `wall_ns` (a fake clock) where the signed bytes themselves must be reproducible.
"""
from __future__ import annotations

import hashlib
import time
from typing import Callable

MAVLINK_EPOCH_UNIX_NS = 1_420_070_400 * 1_000_000_000  # 2015-01-01T00:00:00Z in Unix ns
TIMESTAMP_UNIT_NS = 10_000                            # one signing-timestamp tick = 10 us
TIMESTAMP_MAX = (1 << 48) - 1
NEW_STREAM_WINDOW_10US = 6_000_000                    # one minute: a new stream may lag this much
SIGNATURE_LEN_BYTES = 6


class SigningClock:
    """Local MAVLink signing timestamp [10 us units since 2015-01-01 UTC]; shared by a process's
    encoder (next_send) and receivers (observe, now_10us)."""

    __slots__ = ("_wall_ns", "timestamp_10us")

    def __init__(self, wall_ns: Callable[[], int] = time.time_ns) -> None:
        self._wall_ns = wall_ns
        self.timestamp_10us = 0  # newest timestamp sent or accepted so far

    def wall_10us(self) -> int:
        """The wall clock in signing units (never negative)."""
        t = (self._wall_ns() - MAVLINK_EPOCH_UNIX_NS) // TIMESTAMP_UNIT_NS
        return t if t > 0 else 0

    def next_send(self) -> int:
        """Timestamp for the next outgoing frame: the wall clock, but always > every earlier one."""
        t = self.wall_10us()
        if t <= self.timestamp_10us:
            t = self.timestamp_10us + 1
        if t > TIMESTAMP_MAX:
            t = TIMESTAMP_MAX  # year 2104; a receiver will then refuse repeats as replays
        self.timestamp_10us = t
        return t

    def observe(self, t_10us: int) -> None:
        """A correctly signed frame with timestamp t was accepted: never send older than it."""
        if t_10us > self.timestamp_10us:
            self.timestamp_10us = t_10us

    def now_10us(self) -> int:
        """The local timestamp used to judge a new stream's first timestamp."""
        t = self.wall_10us()
        return t if t > self.timestamp_10us else self.timestamp_10us


def key_hash(secret_key: bytes) -> "hashlib._Hash":
    """SHA-256 state after the 32-byte key; copy() it per frame instead of rehashing the key."""
    if not isinstance(secret_key, (bytes, bytearray)) or len(secret_key) != 32:
        raise ValueError("a MAVLink 2 signing key is exactly 32 bytes (use fcs.icd.key_file)")
    return hashlib.sha256(bytes(secret_key))


def signature(key_state: "hashlib._Hash", signed_part) -> bytes:
    """The 6-byte signature of `signed_part` (the frame from the magic byte through the timestamp)."""
    h = key_state.copy()
    h.update(signed_part)
    return h.digest()[:SIGNATURE_LEN_BYTES]
