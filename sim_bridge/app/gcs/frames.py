"""MAVLink frames of the ground-station port: checking what a ground station sends, and one
sender per stream with its own sequence number (and, optionally, its own signing).

Receiving (`GcsFrameReader.check`): MAVLink 1 or 2, framing, known message id, CRC; then the
signing policy: "off" reads signed and unsigned frames alike (no key: a signature is not checked),
"sign" checks every signed frame (bad signature / replay refused) and reads unsigned ones,
"require" refuses unsigned frames too. Replay protection per (sysid, compid, link_id) stream as
the MAVLink 2 signing spec asks (at most 64 streams; more are refused as replays). Nothing raises.

Sending (`GcsStream`): one per (system id, component id); pymavlink packs the payload (so strings,
arrays and extensions follow mavgen), the stream sets its own sequence number, so a ground
station's loss figure for the stream counts only frames this stream did not deliver. Signed
streams wrap the payload with fcs.icd.mavlink_frame.FrameEncoder (which keeps its own sequence).
"""
from __future__ import annotations

from hmac import compare_digest

from fcs.icd.crc_x25 import x25_crc
from fcs.icd.mavlink_frame import MAGIC_V1, MAGIC_V2, PAYLOAD_OFFSET, FrameEncoder
from fcs.icd.signing import NEW_STREAM_WINDOW_10US, SigningClock, key_hash, signature

# outcome of GcsFrameReader.check (index into REJECT_NAMES when not OK)
OK = 0
NOT_MAVLINK, TRUNCATED, BAD_LENGTH, BAD_FLAGS, UNKNOWN_MSGID, BAD_CRC = 1, 2, 3, 4, 5, 6
UNSIGNED_REFUSED, BAD_SIGNATURE, REPLAY = 7, 8, 9
REJECT_NAMES = ("ok", "not_mavlink", "truncated", "bad_length", "bad_flags", "unknown_msgid", "bad_crc",
                "unsigned_refused", "bad_signature", "replay")
SIGNING_POLICIES = ("off", "sign", "require")
MAX_STREAMS = 64


class GcsFrameReader:
    """Checks one datagram as one MAVLink frame; after OK: msgid, sysid, compid, seq, cls,
    payload_at, payload_len, signed."""

    def __init__(self, dialect, policy: str = "off", secret_key: bytes | None = None,
                 clock: SigningClock | None = None) -> None:
        if policy not in SIGNING_POLICIES:
            raise ValueError(f"signing policy must be one of {SIGNING_POLICIES}, got {policy!r}")
        if policy != "off" and secret_key is None:
            raise ValueError(f"signing policy {policy!r} needs a key")
        self.policy = policy
        self._key = key_hash(secret_key) if policy != "off" else None
        self.clock = clock if clock is not None else SigningClock()
        self._table = {mid: (cls.crc_extra, cls) for mid, cls in dialect.mavlink_map.items()}
        self._streams: dict[tuple[int, int, int], int] = {}
        self.msgid = self.sysid = self.compid = self.seq = -1
        self.cls = None
        self.payload_at = self.payload_len = 0
        self.signed = False

    def check(self, buf, n: int) -> int:
        if n <= 0:
            return NOT_MAVLINK
        magic = buf[0]
        if magic == MAGIC_V2:
            return self._check_v2(buf, n)
        if magic == MAGIC_V1:
            return self._check_v1(buf, n)
        return NOT_MAVLINK

    def _check_v1(self, buf, n: int) -> int:
        if n < 8:
            return TRUNCATED
        plen = buf[1]
        if n < 8 + plen:
            return TRUNCATED
        if n > 8 + plen:
            return BAD_LENGTH
        info = self._table.get(buf[5])
        if info is None:
            return UNKNOWN_MSGID
        end = 6 + plen
        if x25_crc(bytes(buf[1:end]), info[0]) != (buf[end] | (buf[end + 1] << 8)):
            return BAD_CRC
        if self.policy == "require":
            return UNSIGNED_REFUSED
        self._found(buf[5], buf[3], buf[4], buf[2], info[1], 6, plen, False)
        return OK

    def _check_v2(self, buf, n: int) -> int:
        if n < 12:
            return TRUNCATED
        plen, iflags = buf[1], buf[2]
        if iflags & ~0x01:
            return BAD_FLAGS
        end = PAYLOAD_OFFSET + plen
        expected = end + 2 + (13 if iflags else 0)
        if n < expected:
            return TRUNCATED
        if n > expected:
            return BAD_LENGTH
        msgid = buf[7] | (buf[8] << 8) | (buf[9] << 16)
        info = self._table.get(msgid)
        if info is None:
            return UNKNOWN_MSGID
        if x25_crc(bytes(buf[1:end]), info[0]) != (buf[end] | (buf[end + 1] << 8)):
            return BAD_CRC
        signed = bool(iflags)
        if signed and self._key is not None:
            r = self._check_signature(buf, n, end + 2)
            if r != OK:
                return r
        elif not signed and self.policy == "require":
            return UNSIGNED_REFUSED
        self._found(msgid, buf[5], buf[6], buf[4], info[1], PAYLOAD_OFFSET, plen, signed)
        return OK

    def _check_signature(self, buf, n: int, at: int) -> int:
        if not compare_digest(signature(self._key, bytes(buf[:n - 6])), bytes(buf[n - 6:n])):
            return BAD_SIGNATURE
        link_id = buf[at]
        ts = int.from_bytes(bytes(buf[at + 1:at + 7]), "little")
        stream = (buf[5], buf[6], link_id)
        last = self._streams.get(stream)
        if last is None:
            if len(self._streams) >= MAX_STREAMS or ts + NEW_STREAM_WINDOW_10US < self.clock.now_10us():
                return REPLAY
        elif ts <= last:
            return REPLAY
        self._streams[stream] = ts
        self.clock.observe(ts)
        return OK

    def _found(self, msgid, sysid, compid, seq, cls, at, plen, signed) -> None:
        self.msgid, self.sysid, self.compid, self.seq, self.cls = msgid, sysid, compid, seq, cls
        self.payload_at, self.payload_len, self.signed = at, plen, signed

    def payload(self, buf) -> bytes:
        """The last OK frame's full payload (zero-filled after MAVLink 2 truncation; a longer
        payload than the message's is cut to it)."""
        size = self.cls.unpacker.size
        raw = bytes(buf[self.payload_at:self.payload_at + min(self.payload_len, size)])
        return raw + bytes(size - len(raw))

    def fields(self, buf) -> dict:
        """The last OK frame's fields by name (messages without array fields other than strings)."""
        return dict(zip(self.cls.ordered_fieldnames, self.cls.unpacker.unpack(self.payload(buf))))


class GcsStream:
    """Frames from one (system id, component id) with their own sequence numbers."""

    def __init__(self, dialect, system_id: int, component_id: int, secret_key: bytes | None = None,
                 clock: SigningClock | None = None, link_id: int = 0) -> None:
        self.system_id, self.component_id = system_id, component_id
        self._mav = dialect.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._signer = FrameEncoder(secret_key, system_id, component_id, link_id, clock) if secret_key else None
        self._seq = 0
        self.frames = 0

    def encode(self, msg):
        """The frame of pymavlink message `msg` (bytes, or a memoryview valid until the next encode)."""
        self.frames += 1
        if self._signer is None:
            self._mav.seq = self._seq
            self._seq = (self._seq + 1) & 0xFF
            return msg.pack(self._mav)
        unsigned = msg.pack(self._mav)
        plen = unsigned[1]
        self._signer.buf[PAYLOAD_OFFSET:PAYLOAD_OFFSET + plen] = unsigned[PAYLOAD_OFFSET:PAYLOAD_OFFSET + plen]
        cls = type(msg)  # not msg.id: STATUSTEXT has a field called "id"
        return self._signer.finish(cls.id, cls.crc_extra, plen)
