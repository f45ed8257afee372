"""Median cost per message of the link codec, and of pymavlink doing the same, in us.

Run: .venv/bin/python -m sim_bridge.tools.bench.codec [n]. Numbers only (no assertions): this is a
measurement for reports, never a test (wall-clock speed is not asserted anywhere).
"""
from __future__ import annotations

import os
import statistics
import sys
import time

from fcs.law.records import VALID_FULL_STATE, ActuatorCommand, SensorSample
from fcs.icd import reasons as R
from fcs.icd.codec import PLANT_COMPONENT_ID, PLANT_SYSTEM_ID, fcs_codec, plant_codec
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.signing import SigningClock


def _median_us(samples_ns: list[int]) -> float:
    return statistics.median(samples_ns) / 1000.0


def run(n: int = 20000) -> dict[str, float]:
    """{'name': median us} for n messages of each kind."""
    key = os.urandom(32)
    fcs_enc, sensor_rx = fcs_codec(key)
    plant_enc, command_rx = plant_codec(key)
    clock = time.perf_counter_ns
    s, c = SensorSample(), ActuatorCommand()
    s.V_fps, s.h_ft, s.alpha_rad, s.theta_rad, s.valid = 15060.0, 110000.0, 0.0312, 0.0312, VALID_FULL_STATE
    c.elevator_rad, c.throttle = -0.00695, 0.1762
    buf, out_s, out_c = bytearray(65536), SensorSample(), ActuatorCommand()
    t = {k: [] for k in ("encode_sensor", "decode_sensor", "encode_command", "decode_command",
                         "pymavlink_pack_signed_sensor", "pymavlink_parse_verify_sensor")}
    for k in range(n):
        s.step = c.step = k
        t0 = clock(); f = plant_enc.encode_sensor(s); t1 = clock()
        m = len(f); buf[:m] = f
        t2 = clock(); r = sensor_rx.decode(buf, m, out_s); t3 = clock()
        assert r == R.ACCEPTED
        t["encode_sensor"].append(t1 - t0); t["decode_sensor"].append(t3 - t2)
        t0 = clock(); f = fcs_enc.encode_command(c); t1 = clock()
        m = len(f); buf[:m] = f
        t2 = clock(); r = command_rx.decode(buf, m, out_c); t3 = clock()
        assert r == R.ACCEPTED
        t["encode_command"].append(t1 - t0); t["decode_command"].append(t3 - t2)
    d = load_dialect()
    tx = d.MAVLink(None, srcSystem=PLANT_SYSTEM_ID, srcComponent=PLANT_COMPONENT_ID)
    tx.signing.secret_key, tx.signing.sign_outgoing = key, True
    tx.signing.timestamp = SigningClock().wall_10us()
    rx = d.MAVLink(None)
    rx.signing.secret_key = key
    for k in range(n // 4):
        t0 = clock()
        f = d.MAVLink_hsv_sensor_message(k, k, k, 4590.3, 33528.0, 0.0, 0.0, 0.0312, 0.0312, 63, 0).pack(tx)
        t1 = clock()
        t2 = clock(); msg = rx.parse_buffer(f); t3 = clock()
        assert msg and msg[0]._signed
        t["pymavlink_pack_signed_sensor"].append(t1 - t0)
        t["pymavlink_parse_verify_sensor"].append(t3 - t2)
    return {k: _median_us(v) for k, v in t.items()}


if __name__ == "__main__":
    for name, us in run(int(sys.argv[1]) if len(sys.argv) > 1 else 20000).items():
        print(f"{name:32s} {us:6.2f} us (median)")
