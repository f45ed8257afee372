"""Physical plausibility bounds a received sample / command must satisfy (SI wire units).

These are not flight-envelope limits (the controllers handle those): they reject values that
no correct sender can produce, e.g. a negative airspeed or an elevator beyond 90 degrees.
Each bound is an inclusive (low, high) pair, checked on the float32 wire value in SI units.
Configure per field: SensorBounds(airspeed_mps=(3000.0, 6000.0)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from fcs.law.records import MODE_NORMAL, MODE_SAFE, VALID_FULL_STATE

Interval = tuple[float, float]


def _check_interval(name: str, iv: Interval) -> None:
    try:
        lo, hi = float(iv[0]), float(iv[1])
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"bound {name} must be a (low, high) pair of numbers, got {iv!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise ValueError(f"bound {name} must be finite with low <= high, got {iv!r}")


@dataclass(frozen=True)
class SensorBounds:
    """Accepted ranges of HSV_SENSOR fields [SI units] and the allowed `valid` bits."""

    airspeed_mps: Interval = (0.0, 10_000.0)
    altitude_m: Interval = (-1_000.0, 200_000.0)
    pitch_rate_radps: Interval = (-10.0, 10.0)
    flight_path_angle_rad: Interval = (-math.pi / 2, math.pi / 2)
    angle_of_attack_rad: Interval = (-math.pi, math.pi)
    pitch_rad: Interval = (-math.pi, math.pi)
    elevator_applied_rad: Interval = (-math.pi / 2, math.pi / 2)
    throttle_applied: Interval = (0.0, 10.0)
    valid_mask: int = VALID_FULL_STATE  # a set bit outside this mask is OUT_OF_RANGE

    def __post_init__(self) -> None:
        for name in ("airspeed_mps", "altitude_m", "pitch_rate_radps", "flight_path_angle_rad",
                     "angle_of_attack_rad", "pitch_rad", "elevator_applied_rad", "throttle_applied"):
            _check_interval(name, getattr(self, name))
        if not isinstance(self.valid_mask, int) or not 0 <= self.valid_mask <= 0xFFFF:
            raise ValueError(f"valid_mask must be a uint16 bitmask, got {self.valid_mask!r}")

    def flat(self) -> tuple[float, ...]:
        """(lo, hi) x 8 in wire field order: airspeed, altitude, pitch_rate, gamma, alpha, pitch,
        applied elevator, applied throttle."""
        out: list[float] = []
        for iv in (self.airspeed_mps, self.altitude_m, self.pitch_rate_radps,
                   self.flight_path_angle_rad, self.angle_of_attack_rad, self.pitch_rad,
                   self.elevator_applied_rad, self.throttle_applied):
            out += [float(iv[0]), float(iv[1])]
        return tuple(out)


@dataclass(frozen=True)
class CommandBounds:
    """Accepted ranges of HSV_ACTUATOR fields [SI units] and the allowed modes."""

    elevator_rad: Interval = (-math.pi / 2, math.pi / 2)
    throttle: Interval = (0.0, 10.0)  # fraction; the model's thrust law has a branch above 1
    modes: tuple[int, ...] = (MODE_NORMAL, MODE_SAFE)

    def __post_init__(self) -> None:
        _check_interval("elevator_rad", self.elevator_rad)
        _check_interval("throttle", self.throttle)
        if not self.modes or any(not isinstance(m, int) or not 0 <= m <= 255 for m in self.modes):
            raise ValueError(f"modes must be a non-empty tuple of uint8 values, got {self.modes!r}")

    def mode_mask(self) -> int:
        """Bit m set for every allowed mode m (a 256-bit int)."""
        mask = 0
        for m in self.modes:
            mask |= 1 << m
        return mask
