"""Hostile datagrams for process-level link tests: one maker per reject reason.

Frames that need a valid signature with bad content (NaN, out-of-range, wrong system id, stale
step) are signed with the run's key but on link_id 7, a stream of their own, so their signing
timestamps cannot lock the genuine stream out (an insider with the key could; that is what
the key protects).
"""
from __future__ import annotations

import os
import random

from fcs.law.records import VALID_FULL_STATE, ActuatorCommand, SensorSample
from fcs.icd.codec import FCS_COMPONENT_ID, FCS_SYSTEM_ID, PLANT_COMPONENT_ID, PLANT_SYSTEM_ID, LinkEncoder
from fcs.icd.dialect_loader import load_dialect
from frame_faults import flip_bit, set_header_byte, strip_signature

D = load_dialect()
CX_SENSOR = D.MAVLink_hsv_sensor_message.crc_extra
CX_ACTUATOR = D.MAVLink_hsv_actuator_message.crc_extra


def trim_sample(step: int) -> SensorSample:
    s = SensorSample()
    s.step, s.t_us, s.stamp_ns = step, 1000 * step, 1
    s.V_fps, s.h_ft, s.gamma_rad, s.alpha_rad, s.q_radps = 15060.0, 110000.0, 0.0, 0.031227, 0.0
    s.theta_rad = 0.031227
    s.valid = VALID_FULL_STATE
    return s


def command(step: int, elevator: float = -0.007, throttle: float = 0.18) -> ActuatorCommand:
    c = ActuatorCommand()
    c.step, c.t_us, c.stamp_ns, c.elevator_rad, c.throttle = step, 1000 * step, 1, elevator, throttle
    return c


class Hostile:
    """Makers of bad datagrams aimed at the plant (commands) or at the fcs (samples)."""

    def __init__(self, key: bytes, to_plant: bool, seed: int = 1, sys_id: int | None = None) -> None:
        """sys_id: the sender the frames claim (default: the flight computer's lane A, or the plant)."""
        self.rng = random.Random(seed)
        self.to_plant = to_plant
        own, comp = (FCS_SYSTEM_ID, FCS_COMPONENT_ID) if to_plant else (PLANT_SYSTEM_ID, PLANT_COMPONENT_ID)
        sys_id = own if sys_id is None else sys_id
        self.insider = LinkEncoder(key, sys_id, comp, link_id=7)
        self.wrong_sys = LinkEncoder(key, 99, comp, link_id=7)
        self.wrong_key = LinkEncoder(bytes(32), sys_id, comp)
        self.cx = CX_ACTUATOR if to_plant else CX_SENSOR

    def _good(self, enc: LinkEncoder, step: int, **kw) -> bytes:
        if self.to_plant:
            return bytes(enc.encode_command(command(step, **kw)))
        s = trim_sample(step)
        for k, v in kw.items():
            setattr(s, k, v)
        return bytes(enc.encode_sensor(s))

    def spent_frames(self, n: int) -> tuple[list[bytes], bytes]:
        """(n valid signed frames, a guard frame): send the guard first. It is signed later on the
        same stream (so the receiver's replay window moves past the n frames) but has a NaN payload
        (so it is refused). Bit flips of the n frames can then never be accepted: a flip that
        restores one is a replay."""
        frames = [self._good(self.insider, 10**6 + k) for k in range(n)]
        guard = self.make("non_finite")
        return frames, guard

    def make(self, kind: str, step: int = 10**6) -> bytes:
        g = self._good
        if kind == "not_mavlink":
            return bytes([0x42]) + os.urandom(self.rng.randrange(0, 80))
        if kind == "truncated":
            f = g(self.insider, step)
            return f[: self.rng.randrange(1, len(f) - 1)]
        if kind == "bad_crc":
            f = g(self.insider, step)
            return flip_bit(f, 8 * (len(f) - 13 - 2) + self.rng.randrange(16))  # a CRC bit
        if kind == "unknown_msgid":
            return set_header_byte(g(self.insider, step), 7, 0xEE)
        if kind == "unsigned":
            return strip_signature(g(self.insider, step), self.cx)
        if kind == "bad_signature":
            return g(self.wrong_key, step)
        if kind == "wrong_system":
            return g(self.wrong_sys, step)
        if kind == "non_finite":
            return g(self.insider, step, **({"elevator": float("nan")} if self.to_plant else {"h_ft": float("nan")}))
        if kind == "out_of_range":
            return g(self.insider, step, **({"throttle": 50.0} if self.to_plant else {"V_fps": 1e6}))
        if kind == "stale_step":
            return g(self.insider, 0)
        raise ValueError(kind)


PLANT_KINDS = ("not_mavlink", "truncated", "bad_crc", "unknown_msgid", "unsigned", "bad_signature",
               "wrong_system")
CONTENT_KINDS = ("non_finite", "out_of_range")
