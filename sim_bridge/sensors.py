"""Sensor models between plant truth and the sensor message.

`ideal` is the paper's assumption (perfect V, h, q, and gamma, alpha when measured): no model at all,
the truth goes straight into the sample.
"""
from __future__ import annotations


def make_sensor_model(preset: str, dt_s: float, seed: int):
    if preset == "ideal":
        return None
    raise ValueError(f"sensor preset {preset!r} is not available yet")
