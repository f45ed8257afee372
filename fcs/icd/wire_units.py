"""Unit conversion and float32 quantisation at the MAVLink edge.

The wire carries SI units (MAVLink convention: m, m/s, rad, rad/s) in float32, except altitude,
which is float64: at 33.5 km a float32 has a 3.9 mm (0.0128 ft) step, and the sliding mode
observer's h~ injection (k_h/Phi_h = 1333 1/s) turns that step into gamma^ noise that the DSC's
5 ms surface filters amplify into a 10 Hz elevator oscillation of several degrees. The model and the
controllers use the paper's units (ft, ft/s, rad). These functions are the *only* place where the
conversion happens, and the in-process runner calls the very same functions, so a lockstep run over
UDP and an in-process run see bit-identical numbers.

`f32(x)` rounds a Python float to the nearest float32 exactly as `struct.pack('<f', x)` does
(round half to even), which is what pymavlink does when it packs a float field.
"""
from __future__ import annotations

import struct

from fcs.law.records import ActuatorCommand, SensorSample

FT_TO_M = 0.3048  # exact, by definition of the international foot
_F32 = struct.Struct("<f")
_F32X7 = struct.Struct("<7f")   # the sensor's float32 fields, rounded in one call (same rounding as f32)
_F32X2 = struct.Struct("<2f")


def f32(x: float) -> float:
    """Round x to float32 and return it as a Python float (the value the receiver unpacks)."""
    return _F32.unpack(_F32.pack(x))[0]


def sensor_to_wire(s: SensorSample) -> tuple:
    """SensorSample (paper units) -> SI wire values (V m/s, h m, q, gamma, alpha, theta, applied
    elevator rad, applied throttle)."""
    return (s.V_fps * FT_TO_M, s.h_ft * FT_TO_M, s.q_radps, s.gamma_rad, s.alpha_rad, s.theta_rad,
            s.elevator_applied_rad, s.throttle_applied)


def sensor_from_wire(V_mps: float, h_m: float, q_radps: float, gamma_rad: float,
                     alpha_rad: float, theta_rad: float, elevator_rad: float, throttle: float,
                     out: SensorSample) -> None:
    """SI wire values (float32-rounded by the unpacker; altitude float64) -> paper units, into `out`."""
    out.V_fps = V_mps / FT_TO_M
    out.h_ft = h_m / FT_TO_M
    out.q_radps = q_radps
    out.gamma_rad = gamma_rad
    out.alpha_rad = alpha_rad
    out.theta_rad = theta_rad
    out.elevator_applied_rad = elevator_rad
    out.throttle_applied = throttle


def quantise_sensor(s: SensorSample, out: SensorSample) -> None:
    """What the receiver sees after `s` crossed the wire: SI, float32, back to paper units (the same
    arithmetic as sensor_to_wire, packing, unpacking and sensor_from_wire; one call less: the
    in-process loop runs it every step)."""
    out.step = s.step
    out.t_us = s.t_us
    out.stamp_ns = s.stamp_ns
    out.valid = s.valid
    out.plant_flags = s.plant_flags
    V, q, g, a, th, e, t = _F32X7.unpack(_F32X7.pack(s.V_fps * FT_TO_M, s.q_radps, s.gamma_rad, s.alpha_rad,
                                                     s.theta_rad, s.elevator_applied_rad, s.throttle_applied))
    sensor_from_wire(V, s.h_ft * FT_TO_M, q, g, a, th, e, t, out)  # altitude float64


def quantise_command(c: ActuatorCommand, out: ActuatorCommand) -> None:
    """What the plant sees after `c` crossed the wire (elevator rad and throttle in float32)."""
    out.step = c.step
    out.t_us = c.t_us
    out.stamp_ns = c.stamp_ns
    out.mode = c.mode
    out.flags = c.flags
    out.elevator_rad, out.throttle = _F32X2.unpack(_F32X2.pack(c.elevator_rad, c.throttle))
