"""Input check of a sensor sample, shared by the flight computer and the estimators (paper units).

A sample is usable if every channel in `required` is present (valid bit set), and every channel it
carries (valid bit set) is finite and within physical bounds. Channels not measured are ignored.
"""
from __future__ import annotations

import math

from fcs.law.records import (VALID_ALPHA, VALID_GAMMA, VALID_H, VALID_Q, VALID_SMO, VALID_THETA, VALID_V,
                          SensorSample)

REJECT_NON_FINITE, REJECT_OUT_OF_RANGE, REJECT_MISSING_CHANNEL = range(3)
INPUT_REJECT_REASONS = ("non_finite", "out_of_range", "missing_channel")

# (valid bit, attribute, (lo, hi)): a plausible sample at this flight condition.
CHANNELS = (
    (VALID_V, "V_fps", (1000.0, 30000.0)),
    (VALID_H, "h_ft", (0.0, 400000.0)),
    (VALID_Q, "q_radps", (-5.0, 5.0)),
    (VALID_GAMMA, "gamma_rad", (-1.5, 1.5)),
    (VALID_ALPHA, "alpha_rad", (-1.5, 1.5)),
    (VALID_THETA, "theta_rad", (-1.5, 1.5)),
)
BOUNDS = {name: lim for _, name, lim in CHANNELS}


def check_sample(s: SensorSample, required: int = VALID_SMO) -> int:
    """-1 if `s` is usable, else the REJECT_* reason of the first problem found."""
    valid = s.valid
    if valid & required != required:
        return REJECT_MISSING_CHANNEL
    for bit, name, (lo, hi) in CHANNELS:
        if valid & bit:
            v = getattr(s, name)
            if not math.isfinite(v):
                return REJECT_NON_FINITE
            if not lo <= v <= hi:
                return REJECT_OUT_OF_RANGE
    return -1
