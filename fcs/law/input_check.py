"""The one input check of the project: is a sensor sample or an actuator command usable (paper units)?

Used by the flight computer and its estimators (a sample they may use) and by the MAVLink edge
(`fcs.icd.codec`, a datagram's content before it is accepted), so there is one table of bounds and
one list of reasons. A sample is usable if every channel in `required` is present (valid bit set), no
unknown valid bit is set, and every channel it carries is finite and within the physical bounds below;
channels not measured are ignored. The actuator position feedback (applied elevator and throttle) is
always carried. The bounds are plausibility limits (no correct sender produces values outside them),
not the flight envelope.
"""
from __future__ import annotations

import math

from fcs.law.records import (MODE_NORMAL, MODE_SAFE, VALID_ALPHA, VALID_FULL_STATE, VALID_GAMMA, VALID_H,
                             VALID_Q, VALID_SMO, VALID_THETA, VALID_V, ActuatorCommand, SensorSample)

# Reasons, in this order everywhere (fcs.icd.reasons numbers them after the framing and signing reasons).
NON_FINITE, OUT_OF_RANGE, MISSING_CHANNEL = range(3)
REASONS = ("non_finite", "out_of_range", "missing_channel")
USABLE = -1

# (valid bit, attribute, (lo, hi)) of the measured channels [paper units].
SAMPLE_CHANNELS = (
    (VALID_V, "V_fps", (1000.0, 30000.0)),
    (VALID_H, "h_ft", (0.0, 400000.0)),
    (VALID_Q, "q_radps", (-5.0, 5.0)),
    (VALID_GAMMA, "gamma_rad", (-1.5, 1.5)),
    (VALID_ALPHA, "alpha_rad", (-1.5, 1.5)),
    (VALID_THETA, "theta_rad", (-1.5, 1.5)),
)
ELEVATOR_BOUNDS_RAD = (-math.pi / 2, math.pi / 2)   # applied or commanded elevator
THROTTLE_BOUNDS = (0.0, 10.0)                       # fraction; the thrust law (14) has a branch above 1
COMMAND_MODES = (MODE_NORMAL, MODE_SAFE)
BOUNDS = {name: lim for _, name, lim in SAMPLE_CHANNELS}
BOUNDS.update(elevator_rad=ELEVATOR_BOUNDS_RAD, throttle=THROTTLE_BOUNDS)

_V_LO, _V_HI = BOUNDS["V_fps"]
_H_LO, _H_HI = BOUNDS["h_ft"]
_Q_LO, _Q_HI = BOUNDS["q_radps"]
_G_LO, _G_HI = BOUNDS["gamma_rad"]
_A_LO, _A_HI = BOUNDS["alpha_rad"]
_T_LO, _T_HI = BOUNDS["theta_rad"]
_E_LO, _E_HI = ELEVATOR_BOUNDS_RAD
_B_LO, _B_HI = THROTTLE_BOUNDS
_UNKNOWN_VALID = ~VALID_FULL_STATE & 0xFFFF
_isfinite = math.isfinite


def _channel(v: float, lo: float, hi: float) -> int:
    if not _isfinite(v):
        return NON_FINITE
    return USABLE if lo <= v <= hi else OUT_OF_RANGE


def check_sample(s: SensorSample, required: int = VALID_SMO) -> int:
    """USABLE (-1) if `s` is usable, else the reason (NON_FINITE, OUT_OF_RANGE, MISSING_CHANNEL) of the
    first problem found. This runs on every sample (1 kHz): the common case (all present channels in
    range; a NaN fails every comparison) is one expression, the reason is found only for a bad sample."""
    valid = s.valid
    if valid & _UNKNOWN_VALID:
        return OUT_OF_RANGE
    if valid & required != required:
        return MISSING_CHANNEL
    if (_E_LO <= s.elevator_applied_rad <= _E_HI and _B_LO <= s.throttle_applied <= _B_HI
            and (not valid & VALID_V or _V_LO <= s.V_fps <= _V_HI)
            and (not valid & VALID_H or _H_LO <= s.h_ft <= _H_HI)
            and (not valid & VALID_Q or _Q_LO <= s.q_radps <= _Q_HI)
            and (not valid & VALID_GAMMA or _G_LO <= s.gamma_rad <= _G_HI)
            and (not valid & VALID_ALPHA or _A_LO <= s.alpha_rad <= _A_HI)
            and (not valid & VALID_THETA or _T_LO <= s.theta_rad <= _T_HI)):
        return USABLE
    return _first_problem(s, valid)


def _first_problem(s: SensorSample, valid: int) -> int:
    """The reason of the first bad channel of a sample that failed the fast check."""
    r = _channel(s.elevator_applied_rad, _E_LO, _E_HI)
    if r < 0:
        r = _channel(s.throttle_applied, _B_LO, _B_HI)
    for bit, name, (lo, hi) in SAMPLE_CHANNELS:
        if r < 0 and valid & bit:
            r = _channel(getattr(s, name), lo, hi)
    return r


def check_command(c: ActuatorCommand) -> int:
    """USABLE (-1) if the vehicle may apply command `c`, else NON_FINITE or OUT_OF_RANGE (an unknown mode)."""
    r = _channel(c.elevator_rad, _E_LO, _E_HI)
    if r < 0:
        r = _channel(c.throttle, _B_LO, _B_HI)
    if r < 0 and c.mode not in COMMAND_MODES:
        r = OUT_OF_RANGE
    return r
