"""Verification of one received datagram as a signed MAVLink 2 frame from the expected peer.

Checks, in order, and returns the first failing reason (fcs.icd.reasons): framing (magic,
length, incompat flags, known message id, CRC), signature present and correct (computed here
per the MAVLink 2 signing spec, so the reason is known: pymavlink's own check only says False),
sender system/component id, and signing-timestamp freshness.

Replay protection keeps one last-timestamp per stream (sysid, compid, link_id). Only the
expected peer's streams can pass the sender check, so the table is a preallocated list of 256
timestamps indexed by link_id (-1: stream not seen). Spec rules: a known stream must strictly
increase; a new stream's first timestamp is accepted if it is at most one minute behind the
local timestamp (SigningClock.now_10us). The table and the clock are updated only after the
signature has verified, so a forged frame cannot poison a stream (pymavlink's check_signature
stores the timestamp before comparing signatures). Across restarts (fcs.icd.replay_state): the
table can be preset from a saved state, and `floor_10us` refuses, on every stream, any frame signed
at or before it (the newest saved timestamp, or the moment this process started).

One datagram must hold exactly one frame: trailing bytes are BAD_LENGTH. Nothing raises.
"""
from __future__ import annotations

from hmac import compare_digest
from types import ModuleType

from fcs.icd import reasons as R
from fcs.icd.crc_x25 import x25_crc
from fcs.icd.mavlink_frame import (CRC_LEN, HEADER_LEN, IFLAG_SIGNED, MAGIC_V2, SIGN_TS,
                                    SIGNATURE_BLOCK_LEN, check_id)
from fcs.icd.signing import NEW_STREAM_WINDOW_10US, SigningClock, key_hash, signature

_MIN_FRAME = HEADER_LEN + CRC_LEN


class FrameVerifier:
    """After verify() returned ACCEPTED, the attributes describe the frame: msgid, payload_len,
    full_len (the dialect's payload size for msgid), seq, link_id, sign_timestamp_10us."""

    __slots__ = ("_table", "_key", "peer_system_id", "peer_component_id", "clock", "_stream_ts", "floor_10us",
                 "msgid", "payload_len", "full_len", "seq", "sysid", "compid", "link_id",
                 "sign_timestamp_10us")

    def __init__(self, dialect: ModuleType, secret_key: bytes, peer_system_id: int,
                 peer_component_id: int, clock: SigningClock | None = None) -> None:
        # msgid -> (crc_extra, full payload length in bytes), from the generated dialect
        self._table = {mid: (cls.crc_extra, cls.unpacker.size)
                       for mid, cls in dialect.mavlink_map.items()}
        self._key = key_hash(secret_key)
        self.peer_system_id = check_id("peer_system_id", peer_system_id)
        self.peer_component_id = check_id("peer_component_id", peer_component_id)
        self.clock = clock if clock is not None else SigningClock()
        self._stream_ts = [-1] * 256
        self.floor_10us = -1  # frames signed at or before this are replays (fcs.icd.replay_state)
        self.msgid = -1
        self.payload_len = 0
        self.full_len = 0
        self.seq = 0
        self.sysid = 0
        self.compid = 0
        self.link_id = 0
        self.sign_timestamp_10us = 0

    def verify(self, buf: bytes | bytearray, n: int) -> int:
        """Reason code for the datagram buf[:n]: ACCEPTED if a valid fresh signed frame from the
        expected peer (any message kind of the dialect), else the first failing check."""
        if n <= 0 or buf[0] != MAGIC_V2:
            return R.NOT_MAVLINK
        if n < _MIN_FRAME:
            return R.TRUNCATED
        plen = buf[1]
        iflags = buf[2]
        if iflags & ~IFLAG_SIGNED:
            return R.BAD_FLAGS
        end = HEADER_LEN + plen
        expected = end + CRC_LEN + (SIGNATURE_BLOCK_LEN if iflags else 0)
        if n < expected:
            return R.TRUNCATED
        if n > expected:
            return R.BAD_LENGTH
        msgid = buf[7] | (buf[8] << 8) | (buf[9] << 16)
        info = self._table.get(msgid)
        if info is None:
            return R.UNKNOWN_MSGID
        if x25_crc(buf[1:end], info[0]) != (buf[end] | (buf[end + 1] << 8)):
            return R.BAD_CRC
        if not iflags:
            return R.UNSIGNED
        sig_at = n - 6
        if not compare_digest(signature(self._key, buf[:sig_at]), buf[sig_at:n]):
            return R.BAD_SIGNATURE
        sysid = buf[5]
        compid = buf[6]
        if sysid != self.peer_system_id or compid != self.peer_component_id:
            return R.WRONG_SYSTEM
        link_id, ts_lo, ts_hi = SIGN_TS.unpack_from(buf, end + CRC_LEN)
        ts = ts_lo | (ts_hi << 32)
        if ts <= self.floor_10us:
            return R.REPLAY
        last = self._stream_ts[link_id]
        if last >= 0:
            if ts <= last:
                return R.REPLAY
        elif ts + NEW_STREAM_WINDOW_10US < self.clock.now_10us():
            return R.REPLAY
        self._stream_ts[link_id] = ts
        self.clock.observe(ts)
        self.msgid = msgid
        self.payload_len = plen
        self.full_len = info[1]
        self.seq = buf[4]
        self.sysid = sysid
        self.compid = compid
        self.link_id = link_id
        self.sign_timestamp_10us = ts
        return R.ACCEPTED

    def stream_timestamps(self) -> dict[int, int]:
        """{link_id: newest accepted timestamp} of the peer's streams seen so far (off the hot path)."""
        return {i: t for i, t in enumerate(self._stream_ts) if t >= 0}

    def preset_streams(self, streams: dict[int, int]) -> None:
        """Start from a saved table (a restart with the same key): older frames are replays."""
        for link_id, ts in streams.items():
            if 0 <= link_id < 256 and ts > self._stream_ts[link_id]:
                self._stream_ts[link_id] = int(ts)
