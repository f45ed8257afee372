"""The decode boundary under hostile input: never raises, counts every datagram exactly once."""
from __future__ import annotations

import math
import random
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fcs.law.records import VALID_FULL_STATE, ActuatorCommand, SensorSample
from fcs.icd import reasons as R
from fcs.icd.codec import (PLANT_COMPONENT_ID, PLANT_SYSTEM_ID, CommandReceiver, LinkEncoder,
                            SensorReceiver)
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.endpoint import UdpEndpoint
from frame_faults import strip_signature
from fcs.icd.signing import SigningClock

KEY = bytes(range(7, 39))
D = load_dialect()
CX = D.MAVLink_hsv_sensor_message.crc_extra


def trim(step: int) -> SensorSample:
    s = SensorSample()
    s.step, s.t_us, s.stamp_ns = step, 1000 * step, step
    s.V_fps, s.h_ft, s.alpha_rad, s.theta_rad = 15060.0, 110000.0, 0.0312, 0.0312
    s.valid = VALID_FULL_STATE
    return s


# The frames below are signed once, at import; the wall clock of this module's encoder and receivers
# is frozen at that moment, so a long suite running before these tests cannot age them into replays.
T0_NS = time.time_ns()


def frozen_clock() -> SigningClock:
    return SigningClock(lambda: T0_NS)


def receiver() -> SensorReceiver:
    return SensorReceiver(KEY, clock=frozen_clock())


ENC = LinkEncoder(KEY, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID, clock=frozen_clock())
VALID_FRAMES = [bytes(ENC.encode_sensor(trim(k))) for k in range(1, 9)]


@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=400))
def test_arbitrary_bytes_never_raise_and_count_once(data):
    for rx, out in ((SensorReceiver(KEY), SensorSample()), (CommandReceiver(KEY), ActuatorCommand())):
        r = rx.decode(data, len(data), out)
        assert 0 <= r < R.N_REASONS and r != R.DECODER_FAULT
        assert r >= R.FIRST_REJECT  # 2**-48 chance to forge a signature
        assert rx.total() == 1 and rx.counts[r] == 1


mutation = st.one_of(
    st.tuples(st.just("flip"), st.integers(0, 8 * 120)),
    st.tuples(st.just("cut"), st.integers(0, 120)),
    st.tuples(st.just("insert"), st.integers(0, 120), st.integers(0, 255)),
    st.tuples(st.just("set"), st.integers(0, 120), st.integers(0, 255)),
)


@pytest.mark.slow  # thousands of fuzzed frames (3-4 s)
@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(range(len(VALID_FRAMES))), st.lists(mutation, min_size=1, max_size=4))
def test_mutated_valid_frames_never_raise_count_once_and_are_never_accepted(index, mutations):
    frame = bytearray(VALID_FRAMES[index])
    for m in mutations:
        pos = m[1] % max(len(frame), 1)
        if m[0] == "flip" and frame:
            frame[m[1] // 8 % len(frame)] ^= 1 << (m[1] % 8)
        elif m[0] == "cut":
            del frame[m[1]:]
        elif m[0] == "insert":
            frame.insert(pos, m[2])
        elif m[0] == "set" and frame:
            frame[pos] = m[2]
    rx, out = receiver(), SensorSample()
    r = rx.decode(frame, len(frame), out)
    assert rx.total() == 1 and rx.counts[r] == 1 and r != R.DECODER_FAULT
    if bytes(frame) != VALID_FRAMES[index]:
        assert r >= R.FIRST_REJECT, R.reason_name(r)  # CRC and signature cover every byte
        assert out.step == 0
    else:
        assert r == R.ACCEPTED


def _fuzz_datagrams(rng: random.Random, count: int, expected: list[int]):
    """Yield `count` hostile datagrams; expected[reason] += 1 where the outcome is certain."""
    wrong_sys = LinkEncoder(KEY, PLANT_SYSTEM_ID + 1, PLANT_COMPONENT_ID)
    wrong_key = LinkEncoder(bytes(32), PLANT_SYSTEM_ID, PLANT_COMPONENT_ID)
    recent = [VALID_FRAMES[0]]
    for i in range(count):
        kind = i % 10
        if kind == 0:  # random bytes, often starting with the magic
            n = rng.randrange(0, 300)
            d = bytes([0xFD]) + rng.randbytes(n) if rng.random() < 0.5 else rng.randbytes(n)
        elif kind == 1:  # bit flips of a valid frame
            f = bytearray(rng.choice(VALID_FRAMES))
            for b in rng.sample(range(8 * len(f)), rng.randrange(1, 4)):  # distinct bits
                f[b >> 3] ^= 1 << (b & 7)
            d = bytes(f)
        elif kind == 2:  # truncations
            f = rng.choice(VALID_FRAMES)
            d = f[:rng.randrange(len(f))]
        elif kind in (3, 4):  # valid signatures, NaN / inf / absurd payloads
            s = trim(10**6 + i)
            field = rng.choice(("V_fps", "h_ft", "q_radps", "gamma_rad", "alpha_rad", "theta_rad"))
            value = rng.choice((math.nan, math.inf, -math.inf, 1e30, -1e30))
            setattr(s, field, value)
            d = bytes(ENC.encode_sensor(s))
            nonfinite = not math.isfinite(value)
            expected[R.NON_FINITE if nonfinite else R.OUT_OF_RANGE] += 1
        elif kind == 5:  # correctly signed by the wrong system
            d = bytes(wrong_sys.encode_sensor(trim(i)))
            expected[R.WRONG_SYSTEM] += 1
        elif kind == 6:  # signed with the wrong key
            d = bytes(wrong_key.encode_sensor(trim(i)))
            expected[R.BAD_SIGNATURE] += 1
        elif kind == 7:  # unsigned copy of a valid frame
            d = strip_signature(rng.choice(VALID_FRAMES), CX)
            expected[R.UNSIGNED] += 1
        elif kind == 8:  # replay of an already delivered frame
            d = rng.choice(recent)
            expected[R.REPLAY] += 1
        else:  # a valid frame of an unknown message id / another kind
            d = bytes(ENC.frame.encode_raw(0xABCDE, 0, rng.randbytes(rng.randrange(1, 40))))
            expected[R.UNKNOWN_MSGID] += 1
        yield d


@pytest.mark.slow  # thousands of fuzzed frames (3-4 s)
def test_bounded_fuzz_through_a_real_socket_then_a_valid_sample_is_accepted():
    total, batch = 100_000, 250
    rng = random.Random(20240611)
    expected = [0] * R.N_REASONS
    rx, out = receiver(), SensorSample()
    with UdpEndpoint(0) as fcs_ep, UdpEndpoint(0) as attacker:
        attacker.set_peer(fcs_ep.address)
        first = VALID_FRAMES[0]  # delivered first, so later copies of it are replays
        attacker.send(first)
        assert rx.decode(fcs_ep.rx_buf, fcs_ep.recv_wait(2.0), out) == R.ACCEPTED
        t0 = time.perf_counter()
        gen = _fuzz_datagrams(rng, total, expected)
        sent = 0
        while sent < total:
            chunk = 0
            for d in gen:
                assert attacker.send(d)
                sent += 1
                chunk += 1
                if chunk == batch:
                    break
            got = 0
            while got < chunk:  # drain this batch before sending more (bounded wait)
                n = fcs_ep.recv_wait(2.0)
                assert n >= 0, f"datagram lost on loopback after {sent} sent"
                rx.decode(fcs_ep.rx_buf, n, out)
                got += 1
        elapsed = time.perf_counter() - t0
        good = LinkEncoder(KEY, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID, clock=ENC.clock)
        attacker.send(good.encode_sensor(trim(2 * 10**6)))
        assert rx.decode(fcs_ep.rx_buf, fcs_ep.recv_wait(2.0), out) == R.ACCEPTED
        assert out.step == 2 * 10**6
        assert fcs_ep.datagrams_in == total + 2
    assert rx.total() == total + 2
    assert rx.counts[R.ACCEPTED] == 2 and rx.counts[R.DECODER_FAULT] == 0
    # outcomes that need a valid signature cannot come from random damage: exact counts
    for reason in (R.NON_FINITE, R.OUT_OF_RANGE, R.WRONG_SYSTEM, R.REPLAY):
        assert rx.counts[reason] == expected[reason], R.reason_name(reason)
    # damaged frames can also end up here (e.g. a flipped signature bit): at least the crafted
    for reason in (R.BAD_SIGNATURE, R.UNSIGNED, R.UNKNOWN_MSGID):
        assert rx.counts[reason] >= expected[reason] > 0, R.reason_name(reason)
    print(f"\nfuzz: {total} datagrams in {elapsed:.1f} s; {R.counts_by_name(rx.counts)}")
