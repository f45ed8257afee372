"""Codec: bit-identical round trips, pymavlink interop, and every decode reason from a crafted datagram."""
from __future__ import annotations

import math
import struct
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fcs.law.records import (MODE_NORMAL, MODE_SAFE, VALID_FULL_STATE, VALID_SMO, ActuatorCommand,
                          SensorSample)
from fcs.icd import reasons as R
from fcs.icd.codec import (FCS_COMPONENT_ID, FCS_SYSTEM_ID, PLANT_COMPONENT_ID, PLANT_SYSTEM_ID,
                            CommandReceiver, LinkEncodeError, LinkEncoder, SensorReceiver,
                            fcs_codec, plant_codec)
from fcs.icd.dialect_loader import load_dialect
from frame_faults import flip_bit, set_header_byte, strip_signature, tamper_payload
from fcs.icd.signing import MAVLINK_EPOCH_UNIX_NS, SigningClock
from fcs.icd.wire_units import quantise_command, quantise_sensor

KEY = bytes(range(32))
WRONG_KEY = bytes(32)
D = load_dialect()
SENSOR_CX = D.MAVLink_hsv_sensor_message.crc_extra
SENSOR_ID = D.MAVLINK_MSG_ID_HSV_SENSOR


def sample(step_: int, **fields) -> SensorSample:
    """A trim-point sample (paper units) with some fields overridden."""
    s, step = SensorSample(), step_
    s.step, s.t_us, s.stamp_ns = step, 1000 * step, 5_000_000 + step
    s.V_fps, s.h_ft, s.q_radps = 15060.0, 110000.0, 0.0
    s.gamma_rad, s.alpha_rad, s.theta_rad = 0.0, 0.0312, 0.0312
    s.valid, s.plant_flags = VALID_FULL_STATE, 0
    for k, v in fields.items():
        setattr(s, k, v)
    return s


def command(step: int, **fields) -> ActuatorCommand:
    c = ActuatorCommand()
    c.step, c.t_us, c.stamp_ns = step, 1000 * step, 7 + step
    c.elevator_rad, c.throttle, c.mode, c.flags = -0.00695, 0.1762, MODE_NORMAL, 0
    for k, v in fields.items():
        setattr(c, k, v)
    return c


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def same_record(a, b) -> bool:
    """Field-by-field bit identity (floats compared by their 64-bit patterns)."""
    for name in type(a).__slots__:
        x, y = getattr(a, name), getattr(b, name)
        if (bits(x) != bits(y)) if isinstance(x, float) else (x != y):
            return False
    return True


def plant_enc(**kw) -> LinkEncoder:
    return LinkEncoder(kw.pop("key", KEY), kw.pop("sysid", PLANT_SYSTEM_ID),
                       kw.pop("compid", PLANT_COMPONENT_ID), **kw)


def wall_minus(seconds: float):
    """A wall clock running `seconds` behind the real one (negative: ahead)."""
    return lambda: time.time_ns() - int(seconds * 1e9)


@settings(max_examples=200, deadline=None)
@given(V=st.floats(1000.1, 29999.0), h=st.floats(0.0, 399999.0), q=st.floats(-4.999, 4.999),
       g=st.floats(-1.499, 1.499), a=st.floats(-1.499, 1.499), th=st.floats(-1.499, 1.499),
       valid=st.integers(0, VALID_FULL_STATE), flags=st.integers(0, 255),
       t_us=st.integers(0, 2**64 - 1), stamp=st.integers(0, 2**64 - 1))
def test_sensor_round_trip_is_bit_identical_to_quantise_sensor(V, h, q, g, a, th, valid, flags,
                                                                t_us, stamp):
    """Within the input check's bounds (fcs.law.input_check; the float32 rounding stays inside them)."""
    enc, rx = plant_codec(KEY)[0], SensorReceiver(KEY)
    s = sample(3, V_fps=V, h_ft=h, q_radps=q, gamma_rad=g, alpha_rad=a, theta_rad=th,
               valid=valid, plant_flags=flags, t_us=t_us, stamp_ns=stamp)
    frame = bytes(enc.encode_sensor(s))
    got, want = SensorSample(), SensorSample()
    assert rx.decode(frame, len(frame), got) == R.ACCEPTED
    quantise_sensor(s, want)
    assert same_record(got, want)


@settings(max_examples=200, deadline=None)
@given(e=st.floats(-1.5, 1.5), thr=st.floats(0.0, 10.0), mode=st.sampled_from([MODE_NORMAL, MODE_SAFE]),
       flags=st.integers(0, 255), step=st.integers(0, 2**32 - 1))
def test_command_round_trip_is_bit_identical_to_quantise_command(e, thr, mode, flags, step):
    enc, rx = fcs_codec(KEY)[0], CommandReceiver(KEY)
    c = command(step, elevator_rad=e, throttle=thr, mode=mode, flags=flags)
    frame = bytes(enc.encode_command(c))
    got, want = ActuatorCommand(), ActuatorCommand()
    assert rx.decode(frame, len(frame), got) == R.ACCEPTED
    quantise_command(c, want)
    assert same_record(got, want)


def test_accepts_a_frame_signed_by_pymavlink():
    mav = D.MAVLink(None, srcSystem=PLANT_SYSTEM_ID, srcComponent=PLANT_COMPONENT_ID)
    mav.signing.secret_key, mav.signing.sign_outgoing = KEY, True
    mav.signing.timestamp = SigningClock().wall_10us()
    msg = D.MAVLink_hsv_sensor_message(42, 43, 5, 4590.0, 33528.1, 0.0, 0.0, 0.03, 0.03, -0.007, 0.18, 0x3F, 1)
    frame = msg.pack(mav)
    rx, out = SensorReceiver(KEY), SensorSample()
    assert rx.decode(frame, len(frame), out) == R.ACCEPTED
    assert (out.step, out.t_us, out.stamp_ns, out.plant_flags) == (5, 42, 43, 1)
    assert out.h_ft == 33528.1 / 0.3048  # altitude is float64 on the wire


def _valid(step=10, **kw) -> bytes:
    return bytes(plant_enc().encode_sensor(sample(step, **kw)))


def _cases():
    """(id, prefix datagrams that must be ACCEPTED, the crafted datagram, expected reason)."""
    d1 = D.MAVLink(None, srcSystem=PLANT_SYSTEM_ID, srcComponent=PLANT_COMPONENT_ID)
    mav1 = D.MAVLink_heartbeat_message(1, 0, 0, 0, 4, 3).pack(d1, force_mavlink1=True)
    unsigned_v2 = D.MAVLink_hsv_sensor_message(1, 2, 10, 4590.0, 33528.0, 0, 0, 0.03, 0.03, -0.007, 0.18, 63, 0).pack(d1)
    enc = plant_enc()
    v = bytes(enc.encode_sensor(sample(10)))
    fresh = SigningClock()
    old_stream = plant_enc(clock=SigningClock(wall_minus(120.0)))
    recent_stream = plant_enc(clock=SigningClock(wall_minus(30.0)), link_id=3)
    e2 = plant_enc(clock=fresh)
    first = bytes(e2.encode_sensor(sample(10)))
    older = bytes(plant_enc(clock=SigningClock(lambda: MAVLINK_EPOCH_UNIX_NS + 10_000 * (
        int.from_bytes(first[-12:-6], "little") - 1))).encode_sensor(sample(11)))
    payload_long = bytes(D.MAVLink_hsv_sensor_message.unpacker.size) + b"\x01"
    return [
        ("empty", [], b"", R.NOT_MAVLINK),
        ("text", [], b"hello world", R.NOT_MAVLINK),
        ("mavlink1", [], mav1, R.NOT_MAVLINK),
        ("magic_only", [], b"\xfd", R.TRUNCATED),
        ("short_header", [], v[:7], R.TRUNCATED),
        ("one_byte_short", [], v[:-1], R.TRUNCATED),
        ("unknown_iflag", [], set_header_byte(v, 2, 0x03, SENSOR_CX), R.BAD_FLAGS),
        ("trailing_byte", [], v + b"\x00", R.BAD_LENGTH),
        ("two_frames", [], v + v, R.BAD_LENGTH),
        ("payload_too_long", [], bytes(enc.frame.encode_raw(SENSOR_ID, SENSOR_CX, payload_long)),
         R.BAD_LENGTH),
        ("unknown_msgid", [], bytes(enc.frame.encode_raw(51999, 0, b"\x01\x02")), R.UNKNOWN_MSGID),
        ("payload_bit_flip", [], flip_bit(v, 8 * 20 + 3), R.BAD_CRC),
        ("crc_bit_flip", [], flip_bit(v, 8 * (10 + v[1])), R.BAD_CRC),
        ("signature_stripped", [], strip_signature(v, SENSOR_CX), R.UNSIGNED),
        ("pymavlink_unsigned", [], unsigned_v2, R.UNSIGNED),
        ("wrong_key", [], bytes(plant_enc(key=WRONG_KEY).encode_sensor(sample(10))),
         R.BAD_SIGNATURE),
        ("tampered_payload", [], tamper_payload(v, 12, v[22] ^ 0x40, SENSOR_CX), R.BAD_SIGNATURE),
        ("tampered_timestamp", [], flip_bit(v, 8 * (len(v) - 8)), R.BAD_SIGNATURE),
        ("signature_bit_flip", [], flip_bit(v, 8 * len(v) - 1), R.BAD_SIGNATURE),
        ("wrong_sysid", [], bytes(plant_enc(sysid=3).encode_sensor(sample(10))), R.WRONG_SYSTEM),
        ("wrong_compid", [], bytes(plant_enc(compid=9).encode_sensor(sample(10))), R.WRONG_SYSTEM),
        ("replayed", [first], first, R.REPLAY),
        ("older_on_stream", [first], older, R.REPLAY),
        ("new_stream_2min_old", [], bytes(old_stream.encode_sensor(sample(10))), R.REPLAY),
        ("new_stream_30s_old", [], bytes(recent_stream.encode_sensor(sample(10))), R.ACCEPTED),
        ("nan_airspeed", [], _valid(V_fps=math.nan), R.NON_FINITE),
        ("inf_alpha", [], _valid(alpha_rad=-math.inf), R.NON_FINITE),
        ("negative_airspeed", [], _valid(V_fps=-1.0), R.OUT_OF_RANGE),
        ("altitude_1000km", [], _valid(h_ft=1e6 / 0.3048), R.OUT_OF_RANGE),
        ("pitch_rate_100", [], _valid(q_radps=100.0), R.OUT_OF_RANGE),
        ("unknown_valid_bit", [], _valid(valid=VALID_FULL_STATE | 0x40), R.OUT_OF_RANGE),
        ("stale_step", [_valid(10)], _valid(9), R.STALE_STEP),
        ("duplicate_step", [_valid(10)], _valid(10), R.DUPLICATE),
        ("heartbeat", [], bytes(enc.encode_message(D.MAVLink_heartbeat_message(1, 0, 0, 0, 4, 3))), R.OTHER),
        ("smo_only_sample", [], _valid(valid=VALID_SMO), R.ACCEPTED),
    ]


CASES = _cases()  # for the ids and the coverage check; each test rebuilds its datagrams (signing
                  # timestamps are relative to the wall clock, which moves on during a long suite)


@pytest.mark.parametrize("case_id", [c[0] for c in CASES])
def test_each_decode_reason_from_a_crafted_datagram(case_id):
    _, prefix, datagram, expected = next(c for c in _cases() if c[0] == case_id)
    rx, out = SensorReceiver(KEY), SensorSample()
    for p in prefix:
        assert rx.decode(p, len(p), out) == R.ACCEPTED
    before = SensorSample()
    before.copy_from(out)
    buf = bytearray(65536)
    buf[:len(datagram)] = datagram
    got = rx.decode(buf, len(datagram), out)
    assert R.reason_name(got) == R.reason_name(expected)
    assert rx.total() == len(prefix) + 1
    assert rx.counts[expected] == (len(prefix) + 1 if expected == R.ACCEPTED else 1)
    assert rx.counts[R.DECODER_FAULT] == 0
    if expected != R.ACCEPTED:
        assert same_record(out, before), "a rejected datagram must not touch the record"


def test_every_rejection_reason_is_covered_by_a_case():
    covered = {c[3] for c in CASES}
    assert covered >= set(range(R.N_REASONS)) - {R.DECODER_FAULT}


def test_other_message_is_returned_for_the_caller():
    enc, rx, out = plant_enc(), SensorReceiver(KEY), SensorSample()
    f = bytes(enc.encode_message(D.MAVLink_timesync_message(0, 123456789)))
    assert rx.other_message() is None
    assert rx.decode(f, len(f), out) == R.OTHER
    msg = rx.other_message()
    assert msg.get_type() == "TIMESYNC" and msg.ts1 == 123456789
    assert rx.last_step == -1  # OTHER frames do not touch the step logic


def test_step_gaps_are_counted_and_reset_steps_accepts_a_new_run():
    enc, rx, out = plant_enc(), SensorReceiver(KEY), SensorSample()
    for step in (0, 1, 5, 6, 10):
        f = bytes(enc.encode_sensor(sample(step)))
        assert rx.decode(f, len(f), out) == R.ACCEPTED
    assert rx.steps_skipped == 3 + 3 and rx.last_step == 10
    f = bytes(enc.encode_sensor(sample(0)))
    assert rx.decode(f, len(f), out) == R.STALE_STEP
    rx.reset_steps()
    f = bytes(enc.encode_sensor(sample(0)))
    assert rx.decode(f, len(f), out) == R.ACCEPTED and out.step == 0


def test_forged_frame_with_future_timestamp_does_not_poison_the_stream():
    future = SigningClock(wall_minus(-3600.0))
    forged = bytes(plant_enc(key=WRONG_KEY, clock=future).encode_sensor(sample(1)))
    rx, out = SensorReceiver(KEY), SensorSample()
    assert rx.decode(forged, len(forged), out) == R.BAD_SIGNATURE
    good = _valid(2)
    assert rx.decode(good, len(good), out) == R.ACCEPTED


def test_link_ids_are_separate_streams_and_accepted_timestamps_advance_the_clock():
    clock = SigningClock()
    a, b = plant_enc(link_id=0), plant_enc(link_id=1, clock=SigningClock(wall_minus(10.0)))
    rx, out = SensorReceiver(KEY, clock=clock), SensorSample()
    fa, fb = bytes(a.encode_sensor(sample(1))), bytes(b.encode_sensor(sample(2)))
    assert rx.decode(fa, len(fa), out) == R.ACCEPTED
    assert rx.decode(fb, len(fb), out) == R.ACCEPTED  # older timestamp, but its own stream
    ahead = plant_enc(link_id=2, clock=SigningClock(wall_minus(-5.0)))
    fc = bytes(ahead.encode_sensor(sample(3)))
    assert rx.decode(fc, len(fc), out) == R.ACCEPTED
    assert clock.timestamp_10us == int.from_bytes(fc[-12:-6], "little")


@pytest.mark.parametrize("field,value,expected", [
    ("throttle", math.nan, R.NON_FINITE), ("elevator_rad", math.inf, R.NON_FINITE),
    ("elevator_rad", 3.0, R.OUT_OF_RANGE), ("throttle", -0.1, R.OUT_OF_RANGE),
    ("mode", 9, R.OUT_OF_RANGE), ("mode", MODE_SAFE, R.ACCEPTED)])
def test_command_content_checks(field, value, expected):
    enc = LinkEncoder(KEY, FCS_SYSTEM_ID, FCS_COMPONENT_ID)
    rx, out = CommandReceiver(KEY), ActuatorCommand()
    f = bytes(enc.encode_command(command(4, **{field: value})))
    assert rx.decode(f, len(f), out) == expected
    f = bytes(enc.encode_command(command(4)))
    assert rx.decode(f, len(f), out) == (R.DUPLICATE if expected == R.ACCEPTED else R.ACCEPTED)
    f = bytes(enc.encode_command(command(3)))
    assert rx.decode(f, len(f), out) == R.STALE_STEP


def test_plant_cannot_pass_as_the_flight_computer():
    f = bytes(plant_enc().encode_command(command(1)))  # right key, plant's ids
    rx = CommandReceiver(KEY)
    assert rx.decode(f, len(f), ActuatorCommand()) == R.WRONG_SYSTEM


@pytest.mark.parametrize("field,value", [("step", -1), ("step", 2**32), ("valid", 0x10000),
                                         ("V_fps", 1e40), ("t_us", -5), ("plant_flags", 256),
                                         ("h_ft", "high")])
def test_unencodable_sample_is_a_clear_error(field, value):
    with pytest.raises(LinkEncodeError, match="HSV_SENSOR"):
        plant_enc().encode_sensor(sample(1, **{field: value}))


def test_decoder_fault_is_contained_and_counted():
    rx = SensorReceiver(KEY)
    # a caller passing n beyond its buffer: the frame header claims 30 bytes that are not there
    assert rx.decode(b"\xfd\x05\x01", 30, SensorSample()) == R.DECODER_FAULT
    assert rx.counts[R.DECODER_FAULT] == 1 and rx.total() == 1
