"""CRC, signature and key handling of the MAVLink edge, checked against pymavlink itself."""
from __future__ import annotations

import os
import stat

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fcs.icd.codec import PLANT_COMPONENT_ID, PLANT_SYSTEM_ID, LinkEncoder
from fcs.icd.crc_x25 import x25_crc
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.key_file import KeyFileError, generate_key_file, load_key_file
from fcs.icd.signing import MAVLINK_EPOCH_UNIX_NS, SigningClock

KEY = bytes(range(32))


def fixed_wall(t_10us: int):
    """A frozen wall clock reading t_10us signing ticks."""
    return lambda: MAVLINK_EPOCH_UNIX_NS + t_10us * 10_000


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300), st.integers(0, 255))
def test_crc_matches_pymavlink_x25crc(data, extra):
    from pymavlink.generator.mavcrc import x25crc
    ref = x25crc(data)
    assert x25_crc(data) == ref.crc
    ref.accumulate(bytes([extra]))
    assert x25_crc(bytearray(data), extra) == ref.crc
    assert x25_crc(memoryview(data), extra) == ref.crc


def _pymavlink_signer(key: bytes, t_10us: int, link_id: int = 0):
    d = load_dialect()
    mav = d.MAVLink(None, srcSystem=PLANT_SYSTEM_ID, srcComponent=PLANT_COMPONENT_ID)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = t_10us
    return d, mav


@pytest.mark.parametrize("link_id", [0, 7])
def test_signed_frames_are_byte_identical_to_pymavlink(link_id):
    t0 = 316_000_000_000  # about 2025
    d, mav = _pymavlink_signer(KEY, t0, link_id)
    enc = LinkEncoder(KEY, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID, link_id=link_id,
                      clock=SigningClock(fixed_wall(t0)))
    for i in range(3):
        msg = d.MAVLink_hsv_sensor_message(1000 * i, 17 + i, i, 4590.25, 33528.0, 0.001, -0.002,
                                           0.0312, 0.0292, -0.007, 0.18, 0x3F, 0)
        ours = bytes(enc.encode_message(msg))
        mav.seq = i  # pymavlink advances seq in send(), not in pack()
        theirs = msg.pack(mav)  # pymavlink increments its timestamp by one per frame, as we do
        assert ours == theirs


def test_pymavlink_verifies_our_signature_and_refuses_a_wrong_key():
    d = load_dialect()
    enc = LinkEncoder(KEY, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID)
    frame = bytes(enc.encode_message(d.MAVLink_heartbeat_message(1, 0, 0, 0, 4, 3)))
    good = d.MAVLink(None)
    good.signing.secret_key = KEY
    assert good.decode(bytearray(frame))._signed
    bad = d.MAVLink(None)
    bad.signing.secret_key = bytes(32)
    with pytest.raises(Exception, match="signature"):
        bad.decode(bytearray(frame))


def test_signing_clock_epoch_monotonic_and_observe():
    assert SigningClock(lambda: MAVLINK_EPOCH_UNIX_NS).wall_10us() == 0
    assert SigningClock(lambda: 0).wall_10us() == 0  # before 2015: clamped, never negative
    clock = SigningClock(fixed_wall(1000))
    assert [clock.next_send() for _ in range(3)] == [1000, 1001, 1002]  # frozen wall clock
    clock.observe(5000)
    assert clock.now_10us() == 5000 and clock.next_send() == 5001
    clock.observe(10)  # older: ignored
    assert clock.next_send() == 5002


def test_generate_key_file_0600_32_bytes_and_refuses_overwrite(tmp_path):
    old_umask = os.umask(0)  # even a permissive umask must give 0600
    try:
        path = generate_key_file(tmp_path / "link.key")
    finally:
        os.umask(old_umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    key = load_key_file(path)
    assert len(key) == 32 and key == path.read_bytes()
    with pytest.raises(KeyFileError, match="refusing to overwrite"):
        generate_key_file(path)
    assert load_key_file(path) == key
    generate_key_file(path, overwrite=True)
    assert load_key_file(path) != key  # a new random key (2**-256 chance of equality)


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o620, 0o660, 0o644])
def test_load_key_file_refuses_group_or_world_access(tmp_path, mode):
    path = generate_key_file(tmp_path / "k")
    os.chmod(path, mode)
    with pytest.raises(KeyFileError, match="group or others"):
        load_key_file(path)


@pytest.mark.parametrize("size", [0, 31, 33, 64])
def test_load_key_file_refuses_wrong_size(tmp_path, size):
    path = tmp_path / "k"
    path.write_bytes(b"\x01" * size)
    os.chmod(path, 0o600)
    with pytest.raises(KeyFileError, match="exactly 32 bytes"):
        load_key_file(path)


def test_load_key_file_missing_or_not_regular(tmp_path):
    with pytest.raises(KeyFileError, match="does not exist"):
        load_key_file(tmp_path / "nope")
    d = tmp_path / "dir"
    d.mkdir(mode=0o700)
    with pytest.raises(KeyFileError):
        load_key_file(d)


def test_encoder_refuses_a_key_of_the_wrong_length():
    with pytest.raises(ValueError, match="32 bytes"):
        LinkEncoder(b"short", 1, 1)
