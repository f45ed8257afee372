"""Median cost per message of the link codec, and of pymavlink doing the same, in us.

Run: .venv/bin/python -m sim_bridge.tools.bench.codec [n]. Numbers only (nothing is asserted
about speed): this is a measurement for reports, never a test (wall-clock speed is not
asserted anywhere). A frame that does not decode back is an error (RuntimeError).
"""
from __future__ import annotations

import os
import statistics
import sys
import time

from fcs.icd import reasons as R
from fcs.icd.codec import PLANT_COMPONENT_ID, PLANT_SYSTEM_ID, fcs_codec, plant_codec
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.signing import SigningClock
from fcs.law.records import VALID_FULL_STATE, ActuatorCommand, SensorSample

_clock = time.perf_counter_ns


def _median_us(samples_ns: list[int]) -> float:
    return statistics.median(samples_ns) / 1000.0


def _check(ok: bool, what: str) -> None:
    if not ok:
        raise RuntimeError(f"codec benchmark: {what}")


def _time_round_trip(encode, decoder, message, out, buf: bytearray) -> tuple[int, int]:
    """(encode ns, decode ns) of one message through our codec."""
    t0 = _clock()
    frame = encode(message)
    t1 = _clock()
    m = len(frame)
    buf[:m] = frame
    t2 = _clock()
    reason = decoder.decode(buf, m, out)
    t3 = _clock()
    _check(reason == R.ACCEPTED, f"our own frame was rejected (reason {reason})")
    return t1 - t0, t3 - t2


def _codec_times(key: bytes, n: int) -> dict[str, list[int]]:
    fcs_enc, sensor_rx = fcs_codec(key)
    plant_enc, command_rx = plant_codec(key)
    s, c = SensorSample(), ActuatorCommand()
    s.V_fps, s.h_ft, s.alpha_rad, s.theta_rad = 15060.0, 110000.0, 0.0312, 0.0312
    s.valid = VALID_FULL_STATE
    c.elevator_rad, c.throttle = -0.00695, 0.1762
    buf, out_s, out_c = bytearray(65536), SensorSample(), ActuatorCommand()
    t = {k: [] for k in ("encode_sensor", "decode_sensor", "encode_command", "decode_command")}
    for k in range(n):
        s.step = c.step = k
        enc, dec = _time_round_trip(plant_enc.encode_sensor, sensor_rx, s, out_s, buf)
        t["encode_sensor"].append(enc)
        t["decode_sensor"].append(dec)
        enc, dec = _time_round_trip(fcs_enc.encode_command, command_rx, c, out_c, buf)
        t["encode_command"].append(enc)
        t["decode_command"].append(dec)
    return t


def _pymavlink_times(key: bytes, n: int) -> dict[str, list[int]]:
    """The same sensor message packed, signed, parsed and verified by pymavlink itself."""
    d = load_dialect()
    tx = d.MAVLink(None, srcSystem=PLANT_SYSTEM_ID, srcComponent=PLANT_COMPONENT_ID)
    tx.signing.secret_key, tx.signing.sign_outgoing = key, True
    tx.signing.timestamp = SigningClock().wall_10us()
    rx = d.MAVLink(None)
    rx.signing.secret_key = key
    t = {"pymavlink_pack_signed_sensor": [], "pymavlink_parse_verify_sensor": []}
    for k in range(n):
        t0 = _clock()
        f = d.MAVLink_hsv_sensor_message(
            time_usec=k, stamp_ns=k, step=k, airspeed=4590.3, altitude=33528.0, pitch_rate=0.0,
            flight_path_angle=0.0, angle_of_attack=0.0312, pitch=0.0312,
            elevator_applied=-0.00695, throttle_applied=0.1762, valid=63, plant_flags=0).pack(tx)
        t1 = _clock()
        msg = rx.parse_buffer(f)
        t2 = _clock()
        _check(bool(msg) and msg[0]._signed, "pymavlink did not parse a signed frame back")
        t["pymavlink_pack_signed_sensor"].append(t1 - t0)
        t["pymavlink_parse_verify_sensor"].append(t2 - t1)
    return t


def run(n: int = 20000) -> dict[str, float]:
    """{'name': median us} for n messages of each kind (n // 4 for pymavlink)."""
    key = os.urandom(32)
    times = _codec_times(key, n)
    times.update(_pymavlink_times(key, n // 4))
    return {k: _median_us(v) for k, v in times.items()}


if __name__ == "__main__":
    for name, us in run(int(sys.argv[1]) if len(sys.argv) > 1 else 20000).items():
        print(f"{name:32s} {us:6.2f} us (median)")
