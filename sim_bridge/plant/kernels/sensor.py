"""Compiled sensor model: delay rings, noise, bias and quantisation of the six channels (plant.sensors).

`measure(sb, x, xo, noise, row, count)` is the per-sample part of SensorModel.measure (the same
operations in the same order): the truth of state x[xo:xo+7] into each channel's delay ring (filled
with it on the first sample), the oldest entry plus noise row `row` of the block (already scaled and
biased by the same numpy Generator as the reference, drawn by the caller: the same random stream),
quantised, into `last`. The noise draw and the repeat of a step stay in Python
(sim_bridge.plant.kernels.plant_sim.CompiledSensorModel).

Buffer `sb` (S_* offsets): quantum (6), ring offset (6), ring length (6), last (6), then the rings.
"""
from __future__ import annotations

import math

from numba import float64, int64, void

from sim_bridge.plant.kernels.kset import PLANT

S_QUANTUM, S_RING_AT, S_RING_N, S_LAST, S_RINGS = 0, 6, 12, 18, 24
N_CHANNELS = 6


@PLANT.kernel(void(float64[::1], float64[::1], int64, float64[:, ::1], int64, int64))
def measure(sb, x, xo, noise, row, count):
    """One new sample of SensorModel.measure into sb[S_LAST:S_LAST+6] (CHANNELS order)."""
    tr = (x[xo], x[xo + 1], x[xo + 2], x[xo + 3], x[xo + 4], x[xo + 3] + x[xo + 2])
    k = count
    if k == 0:
        for c in range(N_CHANNELS):
            at, n = int(sb[S_RING_AT + c]), int(sb[S_RING_N + c])
            for j in range(n):
                sb[at + j] = tr[c]
    for c in range(N_CHANNELS):
        at, n = int(sb[S_RING_AT + c]), int(sb[S_RING_N + c])
        sb[at + k % n] = tr[c]
        v = sb[at + (k + 1) % n] + noise[row, c]     # the oldest entry: truth(k - delay)
        qs = sb[S_QUANTUM + c]
        if qs > 0.0:
            v = math.floor(v / qs + 0.5) * qs
        sb[S_LAST + c] = v
