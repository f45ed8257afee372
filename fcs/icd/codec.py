"""Codec of the fcs <-> plant link: records <-> signed MAVLink 2 datagrams (HSV_SENSOR, HSV_ACTUATOR).

Encoding goes through fcs.icd.wire_units (paper units -> SI, packed as float32 exactly like
`f32`; altitude as float64), so the receiver's record is bit-identical to `quantise_sensor` / `quantise_command`.
Decoding fills a caller-preallocated record only when the datagram is ACCEPTED, never raises,
and counts every datagram exactly once by reason (fcs.icd.reasons) in `counts`. The content of a
sample or command is checked by the project's one input check (fcs.law.input_check, paper units),
on the decoded record, before it is accepted.

Step logic lives in the receiver: it remembers the last accepted step; a sample/command with a
smaller step is STALE_STEP, the same step again is DUPLICATE, and gaps add to `steps_skipped`.
The first accepted step after construction or `reset_steps()` may be any value. Content checks
(non-finite, bounds) come before the step check, so a rejected datagram never consumes a step.

Typical use (one SigningClock per process, shared by its encoder and receiver):
    enc, rx = fcs_codec(key)                      # in the flight computer
    n = endpoint.recv_nowait()
    if rx.decode(endpoint.rx_buf, n, sample) == ACCEPTED: ...
    endpoint.send(enc.encode_command(cmd))
"""
from __future__ import annotations

import math
import struct
from types import ModuleType

import numpy as np

from fcs.icd import reasons as R
from fcs.law.input_check import check_command, check_sample
from fcs.law.records import ActuatorCommand, SensorSample
from fcs.icd.dialect_loader import DialectError, load_dialect
from fcs.icd.frame_verifier import FrameVerifier
from fcs.icd.mavlink_frame import MAX_FRAME_LEN, MAX_PAYLOAD_LEN, PAYLOAD_OFFSET, FrameEncoder
from fcs.icd.signing import SigningClock
from fcs.icd.wire_units import sensor_from_wire, sensor_to_wire

FCS_SYSTEM_ID = 1
FCS_COMPONENT_ID = 1       # MAV_COMP_ID_AUTOPILOT1
PLANT_SYSTEM_ID = 2
PLANT_COMPONENT_ID = 1
STANDBY_SYSTEM_ID = 3      # lane B, the hot-standby flight computer (its own system: one autopilot per system)
LANE_SYSTEM_IDS = (FCS_SYSTEM_ID, STANDBY_SYSTEM_ID)   # by lane: 0 = A (primary), 1 = B (standby)
LANE_STATUS_NO_SYNC = 0xFFFFFFFF   # HSV_LANE_STATUS.sync_step of a lane that has applied no sync yet
LINK_STATUS_SLOTS = 24     # length of HSV_LINK_STATUS.decode_counts

# wire order of the payload fields (mavgen sorts by type size; checked against the dialect)
_SENSOR_ORDER = ("time_usec", "stamp_ns", "altitude", "step", "airspeed", "pitch_rate",
                 "flight_path_angle", "angle_of_attack", "pitch", "elevator_applied", "throttle_applied",
                 "valid", "plant_flags")
_ACTUATOR_ORDER = ("time_usec", "stamp_ns", "step", "elevator", "throttle", "mode", "flags")


class LinkEncodeError(ValueError):
    """A record field cannot be put on the wire (negative step, value beyond float32, ...)."""


def _message_class(dialect: ModuleType, name: str, order: tuple[str, ...]):
    cls = getattr(dialect, f"MAVLink_{name}_message", None)
    if cls is None or tuple(cls.ordered_fieldnames) != order:
        raise DialectError(f"dialect {dialect.__name__}: {name.upper()} missing or its wire field "
                           f"order is not {order}; the codec must be updated with hsv.xml")
    return cls


class LinkEncoder:
    """Signed frames from one sender (system_id, component_id, link_id). Each encode_* returns a
    memoryview into one reusable buffer, valid until the next encode_* call."""

    def __init__(self, secret_key: bytes, system_id: int, component_id: int, link_id: int = 0,
                 clock: SigningClock | None = None, dialect: ModuleType | None = None) -> None:
        d = dialect if dialect is not None else load_dialect()
        self.frame = FrameEncoder(secret_key, system_id, component_id, link_id, clock)
        self.clock = self.frame.clock
        s = _message_class(d, "hsv_sensor", _SENSOR_ORDER)
        a = _message_class(d, "hsv_actuator", _ACTUATOR_ORDER)
        self._status_cls = d.MAVLink_hsv_link_status_message
        self._sensor = (s.id, s.crc_extra, s.unpacker.size, s.unpacker)
        self._actuator = (a.id, a.crc_extra, a.unpacker.size, a.unpacker)
        self._mav = d.MAVLink(None, srcSystem=system_id, srcComponent=component_id)

    def encode_sensor(self, s: SensorSample) -> memoryview:
        """HSV_SENSOR frame of s (paper units converted to SI float32 by wire_units)."""
        msgid, crc_extra, size, st = self._sensor
        try:
            V, h, q, g, a, th, e, t = sensor_to_wire(s)
            st.pack_into(self.frame.buf, PAYLOAD_OFFSET, s.t_us, s.stamp_ns, h, s.step, V, q, g,
                         a, th, e, t, s.valid, s.plant_flags)
        except (struct.error, OverflowError, TypeError) as exc:
            raise LinkEncodeError(f"HSV_SENSOR step {s.step!r} cannot be encoded: {exc}") from None
        return self.frame.finish(msgid, crc_extra, size)

    def encode_command(self, c: ActuatorCommand) -> memoryview:
        """HSV_ACTUATOR frame of c (elevator rad, throttle fraction as float32)."""
        msgid, crc_extra, size, st = self._actuator
        try:
            st.pack_into(self.frame.buf, PAYLOAD_OFFSET, c.t_us, c.stamp_ns, c.step,
                         c.elevator_rad, c.throttle, c.mode, c.flags)
        except (struct.error, OverflowError, TypeError) as exc:
            raise LinkEncodeError(f"HSV_ACTUATOR step {c.step!r} cannot be encoded: {exc}") from None
        return self.frame.finish(msgid, crc_extra, size)

    def encode_link_status(self, uptime_usec: int, datagrams_in: int, datagrams_out: int,
                           steps_skipped: int, tlog_dropped: int, decode_counts) -> memoryview:
        """HSV_LINK_STATUS frame (about 1 Hz, off the hot path); counters saturate at 2**32-1."""
        cap = 0xFFFFFFFF
        counts = [min(int(x), cap) for x in list(decode_counts)[:LINK_STATUS_SLOTS]]
        counts += [0] * (LINK_STATUS_SLOTS - len(counts))
        msg = self._status_cls(max(0, int(uptime_usec)), min(int(datagrams_in), cap),
                               min(int(datagrams_out), cap), min(int(steps_skipped), cap),
                               min(int(tlog_dropped), cap), counts)
        return self.encode_message(msg)

    def encode_message(self, msg) -> memoryview:
        """Signed frame of any dialect message object (HEARTBEAT, TIMESYNC, ...), off the hot path.

        pymavlink packs the payload (so arrays, strings and extensions follow mavgen exactly);
        this encoder adds its own header, sequence number and signature.
        """
        try:
            unsigned = msg.pack(self._mav)
        except Exception as exc:
            raise LinkEncodeError(f"{msg.get_type()} cannot be encoded: {exc}") from None
        plen = unsigned[1]
        self.frame.buf[PAYLOAD_OFFSET:PAYLOAD_OFFSET + plen] = unsigned[PAYLOAD_OFFSET:PAYLOAD_OFFSET + plen]
        cls = type(msg)  # not msg.id: STATUSTEXT and CANFD_FRAME have a field called "id"
        return self.frame.finish(cls.id, cls.crc_extra, plen)


class _Receiver:
    """Shared part of the receivers: verification, counters, step logic, OTHER messages."""

    def __init__(self, dialect: ModuleType | None, secret_key: bytes, peer_system_id: int,
                 peer_component_id: int, clock: SigningClock | None) -> None:
        d = dialect if dialect is not None else load_dialect()
        self.dialect = d
        self.verifier = FrameVerifier(d, secret_key, peer_system_id, peer_component_id, clock)
        self.clock = self.verifier.clock
        self.counts = np.zeros(R.N_REASONS, dtype=np.uint64)  # datagrams by reason code
        self.last_step = -1
        self.steps_skipped = 0
        self._pad = bytearray(MAX_PAYLOAD_LEN)
        self._other = bytearray(MAX_FRAME_LEN)
        self._other_len = 0
        self._mav = d.MAVLink(None)

    def _bind_message(self, name: str, order: tuple[str, ...]) -> None:
        """The message kind this receiver accepts: id, payload size, unpacker, zero padding."""
        cls = _message_class(self.dialect, name, order)
        self._msgid = cls.id
        self._full = cls.unpacker.size
        self._st = cls.unpacker
        self._zeros = bytes(self._full)

    def reset_steps(self) -> None:
        """Accept any step next (e.g. the peer started a new run); keeps the counters."""
        self.last_step = -1

    def _step_check(self, step: int) -> int:
        last = self.last_step
        if step <= last:
            return R.STALE_STEP if step < last else R.DUPLICATE
        if last >= 0 and step > last + 1:
            self.steps_skipped += step - last - 1
        self.last_step = step
        return R.ACCEPTED

    def _payload(self, buf, full: int, zeros: bytes):
        """(buffer, offset) holding the full payload: in place, or zero-filled into _pad."""
        plen = self.verifier.payload_len
        if plen == full:
            return buf, PAYLOAD_OFFSET
        pad = self._pad
        pad[0:full] = zeros
        pad[0:plen] = buf[PAYLOAD_OFFSET:PAYLOAD_OFFSET + plen]
        return pad, 0

    def _keep_other(self, buf, n: int) -> int:
        self._other[0:n] = buf[0:n]
        self._other_len = n
        return R.OTHER

    def decode(self, buf: bytes | bytearray, n: int, out) -> int:
        """Reason code for datagram buf[:n]; on ACCEPTED `out` (the receiver's record type) holds it."""
        try:
            r = self._decode(buf, n, out)
        except Exception:  # a decoder bug must not stop the 1 kHz loop; counted, must stay 0
            r = R.DECODER_FAULT
        self.counts[r] += 1
        return r

    def _decode(self, buf, n: int, out) -> int:
        """Framing, CRC, signature, sender, freshness (FrameVerifier), then the message's content."""
        v = self.verifier
        r = v.verify(buf, n)
        if r != R.ACCEPTED:
            return r
        if v.msgid != self._msgid:
            return self._keep_other(buf, n)
        if v.payload_len > self._full:
            return R.BAD_LENGTH
        src, off = self._payload(buf, self._full, self._zeros)
        return self._content(src, off, out)

    def _content(self, src, off: int, out) -> int:
        raise NotImplementedError

    def other_message(self):
        """The pymavlink message object of the last OTHER datagram (allocates; off the hot path),
        or None if there was none."""
        if self._other_len == 0:
            return None
        try:
            return self._mav.decode(bytearray(self._other[:self._other_len]))
        except Exception:
            return None

    def total(self) -> int:
        """Datagrams seen (sum of counts)."""
        return int(self.counts.sum())


class SensorReceiver(_Receiver):
    """The flight computer's receiver of HSV_SENSOR from the plant."""

    def __init__(self, secret_key: bytes, peer_system_id: int = PLANT_SYSTEM_ID,
                 peer_component_id: int = PLANT_COMPONENT_ID, clock: SigningClock | None = None,
                 dialect: ModuleType | None = None) -> None:
        super().__init__(dialect, secret_key, peer_system_id, peer_component_id, clock)
        self._bind_message("hsv_sensor", _SENSOR_ORDER)
        self._scratch = SensorSample()

    @property
    def decoded(self) -> SensorSample:
        """The last sample whose content passed the checks, accepted or not (a DUPLICATE's flags:
        a resent sample may say that this lane commands now)."""
        return self._scratch

    def _content(self, src, off: int, out: SensorSample) -> int:
        t_us, stamp_ns, h, step, V, q, g, a, th, ea, ta, valid, flags = self._st.unpack_from(src, off)
        s = self._scratch
        s.step, s.t_us, s.stamp_ns, s.valid, s.plant_flags = step, t_us, stamp_ns, valid, flags
        sensor_from_wire(V, h, q, g, a, th, ea, ta, s)
        r = check_sample(s, 0)   # content only: which channels the fcs needs is the law's business
        if r >= 0:
            return R.CONTENT_BASE + r
        r = self._step_check(step)
        if r == R.ACCEPTED:
            out.copy_from(s)
        return r


class CommandReceiver(_Receiver):
    """The plant's receiver of HSV_ACTUATOR from the flight computer."""

    def __init__(self, secret_key: bytes, peer_system_id: int = FCS_SYSTEM_ID,
                 peer_component_id: int = FCS_COMPONENT_ID, clock: SigningClock | None = None,
                 dialect: ModuleType | None = None) -> None:
        super().__init__(dialect, secret_key, peer_system_id, peer_component_id, clock)
        self._bind_message("hsv_actuator", _ACTUATOR_ORDER)
        self._scratch = ActuatorCommand()

    def _content(self, src, off: int, out: ActuatorCommand) -> int:
        c = self._scratch
        c.t_us, c.stamp_ns, c.step, c.elevator_rad, c.throttle, c.mode, c.flags = self._st.unpack_from(src, off)
        r = check_command(c)
        if r >= 0:
            return R.CONTENT_BASE + r
        r = self._step_check(c.step)
        if r == R.ACCEPTED:
            out.copy_from(c)
        return r


def fcs_codec(secret_key: bytes, clock: SigningClock | None = None,
              lane: int = 0) -> tuple[LinkEncoder, SensorReceiver]:
    """Encoder (as the flight computer of `lane`: 0 primary, 1 standby) and sensor receiver (from the
    plant), one shared clock."""
    clock = clock if clock is not None else SigningClock()
    return (LinkEncoder(secret_key, LANE_SYSTEM_IDS[lane], FCS_COMPONENT_ID, clock=clock),
            SensorReceiver(secret_key, clock=clock))


def plant_codec(secret_key: bytes, clock: SigningClock | None = None) -> tuple[LinkEncoder, CommandReceiver]:
    """Encoder (as the plant) and command receiver (from the flight computer), one shared clock."""
    clock = clock if clock is not None else SigningClock()
    return (LinkEncoder(secret_key, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID, clock=clock),
            CommandReceiver(secret_key, clock=clock))
