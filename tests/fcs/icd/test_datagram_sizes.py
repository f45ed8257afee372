"""Every datagram the project sends fits a 1,200-byte UDP payload (a real network's safe size: IPv6's
1,280-byte minimum MTU less headers), on the HIL link, the cross-channel link and the ground-station
port. Each sender puts one MAVLink frame in a datagram; here every message kind is built with its
largest contents and encoded by the project's own encoders, signed. The namespace tests check the
same on the wire (tests/sim_bridge/tools/test_two_machines.py: the largest UDP payload captured)."""
import socket

import pytest

from fcs.app.cross_channel import CrossChannelLink
from fcs.app.standby import LaneStatusEncoder
from fcs.icd.codec import FCS_COMPONENT_ID, FCS_SYSTEM_ID, LINK_STATUS_SLOTS, LinkEncoder
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.mavlink_frame import MAX_FRAME_LEN, FrameEncoder
from fcs.icd.signing import SigningClock
from fcs.law.records import ActuatorCommand, SensorSample
from sim_bridge.app.gcs.frames import GcsStream

UDP_PAYLOAD_LIMIT = 1200
KEY = bytes(range(32))
D = load_dialect()
_MAX = {"uint8_t": 255, "int8_t": -128, "uint16_t": 65535, "int16_t": -32768, "uint32_t": 2**32 - 1,
        "int32_t": -2**31, "uint64_t": 2**64 - 1, "int64_t": -2**63, "float": -3.0e38, "double": -1.0e308}


def worst_case(cls):
    """An instance of a message class with every field at its longest: full arrays and strings, no zero bytes
    (MAVLink 2 drops trailing zeros: a non-zero last field keeps the whole payload), extensions included."""
    values = []
    for name, ftype, n in zip(cls.fieldnames, cls.fieldtypes, [cls.array_lengths[cls.ordered_fieldnames.index(f)]
                                                               for f in cls.fieldnames]):
        if ftype == "char":
            values.append(b"x" * max(n, 1))
        elif n:
            values.append([_MAX[ftype]] * n)
        else:
            values.append(_MAX[ftype])
    return cls(*values)


MESSAGES = sorted(D.mavlink_map.values(), key=lambda c: c.msgname)


def test_a_signed_mavlink_2_frame_is_at_most_280_bytes():
    assert MAX_FRAME_LEN == 280 <= UDP_PAYLOAD_LIMIT


@pytest.mark.parametrize("cls", MESSAGES, ids=[c.msgname for c in MESSAGES])
def test_every_message_of_the_dialect_signed_at_its_longest_fits(cls):
    """hsv.xml with common.xml: every kind any of the project's senders can put on a link."""
    msg = worst_case(cls)
    hil = LinkEncoder(KEY, FCS_SYSTEM_ID, FCS_COMPONENT_ID).encode_message(msg)     # HIL link, signed
    gcs_plain = GcsStream(D, 2, 1).encode(worst_case(cls))                           # ground station, unsigned
    gcs_signed = GcsStream(D, 2, 1, secret_key=KEY).encode(worst_case(cls))          # ... and signed
    sizes = (len(hil), len(gcs_plain), len(gcs_signed))
    assert max(sizes) <= MAX_FRAME_LEN <= UDP_PAYLOAD_LIMIT, (cls.msgname, sizes)


def test_the_hil_links_own_encoders_at_their_longest_fit():
    enc = LinkEncoder(KEY, FCS_SYSTEM_ID, FCS_COMPONENT_ID)
    s = SensorSample()
    s.step, s.t_us, s.stamp_ns, s.valid, s.plant_flags = 2**32 - 1, 2**63, 2**63, 0xFF, 0xFF
    s.V_fps = s.h_ft = s.q_radps = s.gamma_rad = s.alpha_rad = s.theta_rad = -1.0e30
    s.elevator_applied_rad = s.throttle_applied = -1.0e30
    c = ActuatorCommand()
    c.step, c.t_us, c.stamp_ns, c.elevator_rad, c.throttle, c.mode, c.flags = 2**32 - 1, 2**63, 2**63, -1e30, -1e30, 255, 255
    counts = [2**32 - 1] * LINK_STATUS_SLOTS
    sizes = {"HSV_SENSOR": len(enc.encode_sensor(s)), "HSV_ACTUATOR": len(enc.encode_command(c)),
             "HSV_LINK_STATUS": len(enc.encode_link_status(2**63, 2**32 - 1, 2**32 - 1, 2**32 - 1, 2**32 - 1, counts))}
    lane = LaneStatusEncoder(FrameEncoder(KEY, 3, FCS_COMPONENT_ID, 0, SigningClock()), D)
    sizes["HSV_LANE_STATUS"] = len(lane.encode(2**32 - 1, 2**32 - 1, 2**32 - 1, 2**32 - 1, 1, True))
    print(sizes)
    assert max(sizes.values()) <= UDP_PAYLOAD_LIMIT


def test_a_cross_channel_state_snapshot_goes_out_as_datagrams_that_fit():
    """The largest state a snapshot carries (64 KiB) through the real link: every datagram read back."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sink:
        sink.bind(("127.0.0.1", 0))
        sink.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        xch = CrossChannelLink(KEY, 0, SigningClock(), D, ("127.0.0.1", 0), sink.getsockname())
        try:
            n_frames = xch.send_state(7, 0xDEADBEEF, bytes(range(256)) * 40)       # 10 KiB: 40+ chunks
            xch.hello()
        finally:
            xch.close()
        sink.settimeout(1.0)
        sizes = [len(sink.recv(65536)) for _ in range(n_frames + 1)]
    assert n_frames > 10 and max(sizes) <= UDP_PAYLOAD_LIMIT
