"""The link over real UDP sockets on 127.0.0.1: round trips, peer rule, unsigned refusal, counters."""
from __future__ import annotations

import os
import random
import socket
import struct
import subprocess
import sys

import pytest

from fcs.law.records import MODE_SAFE, VALID_FULL_STATE, ActuatorCommand, SensorSample
from fcs.icd import reasons as R
from fcs.icd.codec import PLANT_COMPONENT_ID, PLANT_SYSTEM_ID, fcs_codec, plant_codec
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.endpoint import UdpEndpoint
from frame_faults import strip_signature
from fcs.icd.wire_units import quantise_command, quantise_sensor

KEY = bytes(range(100, 132))
D = load_dialect()
WAIT_S = 2.0  # upper bound for one datagram to cross loopback; never reached in a passing run


def bits_equal(a, b) -> bool:
    for name in type(a).__slots__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, float):
            if struct.pack("<d", x) != struct.pack("<d", y):
                return False
        elif x != y:
            return False
    return True


@pytest.fixture
def pair():
    """(fcs endpoint, plant endpoint); the fcs knows the plant's address, the plant learns."""
    plant = UdpEndpoint(0)
    fcs = UdpEndpoint(0, peer=("127.0.0.1", plant.port))
    yield fcs, plant
    fcs.close()
    plant.close()


def _hello(fcs_enc, fcs_ep, plant_ep, plant_rx) -> None:
    """The flight computer speaks first (HEARTBEAT) so the plant learns its address."""
    cmd = ActuatorCommand()
    assert fcs_ep.send(fcs_enc.encode_message(D.MAVLink_heartbeat_message(1, 0, 0, 0, 4, 3)))
    n = plant_ep.recv_wait(WAIT_S)
    assert plant_rx.decode(plant_ep.rx_buf, n, cmd) == R.OTHER
    assert plant_ep.adopt_source() and plant_ep.peer == fcs_ep.address


def test_lockstep_round_trip_of_both_messages_is_bit_identical(pair):
    fcs_ep, plant_ep = pair
    fcs_enc, fcs_rx = fcs_codec(KEY)
    plant_enc, plant_rx = plant_codec(KEY)
    assert not plant_ep.send(b"x") and plant_ep.send_no_peer == 1  # peer unknown yet
    _hello(fcs_enc, fcs_ep, plant_ep, plant_rx)
    rng = random.Random(7)
    s, got_s, want_s = SensorSample(), SensorSample(), SensorSample()
    c, got_c, want_c = ActuatorCommand(), ActuatorCommand(), ActuatorCommand()
    steps = 300
    for k in range(steps):
        s.step, s.t_us, s.stamp_ns = k, 1000 * k, 10**12 + 997 * k
        s.V_fps = 15060.0 + rng.uniform(-200, 200)
        s.h_ft = 110000.0 + rng.uniform(-3000, 3000)
        s.q_radps, s.gamma_rad = rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.05)
        s.alpha_rad, s.theta_rad = rng.uniform(-0.1, 0.2), rng.uniform(-0.1, 0.2)
        s.valid, s.plant_flags = rng.choice([VALID_FULL_STATE, 0b10011, 0]), rng.randrange(256)
        assert plant_ep.send(plant_enc.encode_sensor(s))
        n = fcs_ep.recv_wait(WAIT_S)
        assert fcs_rx.decode(fcs_ep.rx_buf, n, got_s) == R.ACCEPTED
        quantise_sensor(s, want_s)
        assert bits_equal(got_s, want_s)
        c.step, c.t_us, c.stamp_ns = got_s.step, got_s.t_us, got_s.stamp_ns
        c.elevator_rad, c.throttle = rng.uniform(-0.3, 0.3), rng.uniform(0.0, 1.5)
        c.mode, c.flags = rng.choice([0, MODE_SAFE]), rng.randrange(256)
        assert fcs_ep.send(fcs_enc.encode_command(c))
        n = plant_ep.recv_wait(WAIT_S)
        assert plant_rx.decode(plant_ep.rx_buf, n, got_c) == R.ACCEPTED
        quantise_command(c, want_c)
        assert bits_equal(got_c, want_c)
    assert fcs_rx.counts[R.ACCEPTED] == steps == fcs_rx.total()
    assert plant_rx.counts[R.ACCEPTED] == steps and plant_rx.counts[R.OTHER] == 1
    assert fcs_ep.datagrams_in == plant_ep.datagrams_out == steps
    assert plant_ep.datagrams_in == fcs_ep.datagrams_out == steps + 1
    assert fcs_ep.bytes_in == plant_ep.bytes_out > 0 and plant_ep.bytes_in == fcs_ep.bytes_out > 0
    assert fcs_ep.recv_nowait() == -1 and plant_ep.recv_nowait() == -1  # nothing left over


def test_unsigned_frames_are_refused_through_a_real_socket(pair):
    """The pymavlink version-switch pitfall: unsigned MAVLink 2 and MAVLink 1 never get in."""
    fcs_ep, plant_ep = pair
    plant_enc, _ = plant_codec(KEY)
    _, fcs_rx = fcs_codec(KEY)
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        mav = D.MAVLink(None, srcSystem=PLANT_SYSTEM_ID, srcComponent=PLANT_COMPONENT_ID)
        good = bytes(plant_enc.encode_sensor(SensorSample()))
        unsigned = [
            D.MAVLink_hsv_sensor_message(1, 2, 50, 4590.0, 33528.0, 0, 0, 0.03, 0.03, -0.007, 0.18, 63, 0).pack(mav),
            strip_signature(good, D.MAVLink_hsv_sensor_message.crc_extra),
            D.MAVLink_heartbeat_message(1, 0, 0, 0, 4, 3).pack(mav, force_mavlink1=True),
        ]
        out = SensorSample()
        for frame in [good] + unsigned:
            raw.sendto(frame, fcs_ep.address)
            n = fcs_ep.recv_wait(WAIT_S)
            fcs_rx.decode(fcs_ep.rx_buf, n, out)
        assert out.step == 0  # only the signed sample was applied
        assert fcs_rx.counts[R.ACCEPTED] == 1
        assert fcs_rx.counts[R.UNSIGNED] == 2 and fcs_rx.counts[R.NOT_MAVLINK] == 1
    finally:
        raw.close()


@pytest.mark.process
def test_mavutil_after_import_fcs_link_keeps_its_signing_key():
    """With fcs.icd imported first (MAVLINK20 set), a pymavlink mavutil receiver with signing
    still refuses an unsigned frame after it has seen MAVLink 2 traffic."""
    code = f"""
import fcs.icd, socket
from pymavlink import mavutil
from fcs.icd.codec import plant_codec
from fcs.law.records import SensorSample
from fcs.icd.dialect_loader import register_with_mavutil
register_with_mavutil()
key = bytes(range(100, 132))
m = mavutil.mavlink_connection("udpin:127.0.0.1:0", dialect="hsv")
m.setup_signing(key, sign_outgoing=False)
port = m.port.getsockname()[1]
tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
enc, _ = plant_codec(key)
tx.sendto(bytes(enc.encode_sensor(SensorSample())), ("127.0.0.1", port))
a = m.recv_match(blocking=True, timeout=5)
mav = m.mav.__class__(None, srcSystem=2, srcComponent=1)
tx.sendto(mavutil.mavlink.MAVLink_heartbeat_message(1, 0, 0, 0, 4, 3).pack(mav), ("127.0.0.1", port))
b = m.recv_match(blocking=True, timeout=1)
print(a.get_type(), a._signed, b.get_type() if b else None, m.mav.signing.secret_key == key)
"""
    env = {k: v for k, v in os.environ.items() if k != "MAVLINK20"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    first, signed, second, key_kept = out.stdout.split()
    assert (first, signed, key_kept) == ("HSV_SENSOR", "True", "True")
    assert second in ("None", "BAD_DATA")  # refused: never returned as a HEARTBEAT


def test_plant_learns_peer_only_from_authentic_message_and_follows_a_restart(pair):
    fcs_ep, plant_ep = pair
    fcs_enc, _ = fcs_codec(KEY)
    _, plant_rx = plant_codec(KEY)
    cmd = ActuatorCommand()
    stranger = UdpEndpoint(0, peer=("127.0.0.1", plant_ep.port))
    try:
        stranger.send(b"\xfd garbage")
        n = plant_ep.recv_wait(WAIT_S)
        assert plant_rx.decode(plant_ep.rx_buf, n, cmd) != R.ACCEPTED
        assert plant_ep.peer is None  # the caller adopts only authentic sources
        _hello(fcs_enc, fcs_ep, plant_ep, plant_rx)
        # the flight computer restarts on a new port: followed on its first authentic message
        fcs_ep.close()
        restarted = UdpEndpoint(0, peer=("127.0.0.1", plant_ep.port))
        c = ActuatorCommand()
        c.step = 1
        restarted.send(fcs_enc.encode_command(c))
        n = plant_ep.recv_wait(WAIT_S)
        assert plant_rx.decode(plant_ep.rx_buf, n, cmd) == R.ACCEPTED
        assert plant_ep.adopt_source() and plant_ep.peer == restarted.address
        assert plant_ep.peer_changes == 1
        assert plant_ep.send(b"to the new address") and restarted.recv_wait(WAIT_S) == 18
        restarted.close()
    finally:
        stranger.close()


def test_locked_peer_drops_foreign_datagrams_in_the_kernel_and_counts_them():
    plant = UdpEndpoint(0, lock_peer=True)
    fcs = UdpEndpoint(0, peer=("127.0.0.1", plant.port))
    other = UdpEndpoint(0, peer=("127.0.0.1", plant.port))
    try:
        fcs.send(b"first")
        assert plant.recv_wait(WAIT_S) == 5
        plant.adopt_source()
        assert plant.filtering  # a locked peer: the kernel admits its address only
        other.send(b"foreign")
        fcs.send(b"again!")
        assert plant.recv_wait(WAIT_S) == 6 and plant.rx_buf[:6] == b"again!"
        # the foreign datagram never reached the queue: the drop count came with the next datagram
        assert plant.kernel_drops == 1 and plant.foreign_in == 0 and plant.datagrams_in == 2
        assert plant.read_kernel_drops() == 1
        assert not plant.adopt_source() and plant.peer == fcs.address
    finally:
        for ep in (plant, fcs, other):
            ep.close()


def test_recv_wait_times_out_and_recv_nowait_never_blocks():
    with UdpEndpoint(0) as ep:
        assert ep.recv_nowait() == -1
        assert ep.recv_wait(0.02) == -1
        assert ep.recv_wait(0.0) == -1
        with UdpEndpoint(0, peer=ep.address) as tx:
            big = bytes(range(256)) * 200  # 51,200 bytes: larger than any frame, fits rx_buf
            assert tx.send(big)
            assert ep.recv_wait(WAIT_S) == len(big) and ep.rx_buf[:len(big)] == big


def test_bind_error_is_clear():
    with UdpEndpoint(0) as ep:
        with pytest.raises(OSError, match="cannot bind UDP 127.0.0.1"):
            UdpEndpoint(ep.port)
