"""Compiled sensor model: delay rings, noise, bias and quantisation of the six channels (plant.sensors).

`measure(sb, x, xo, noise, row, count)` is the per-sample part of SensorModel.measure (the same
operations in the same order): the truth of state x[xo:xo+7] into each channel's delay ring (filled
with it on the first sample), the oldest entry plus noise row `row` of the block (already scaled and
biased by the same numpy Generator as the reference, drawn by the caller: the same random stream),
quantised, into `last`. The noise draw and the repeat of a step stay in Python
(sim_bridge.plant.kernels.plant_sim.CompiledSensorModel). `sample(...)` is PlantSim.sample's values in
one call (the measurement included), for CompiledPlantSim.

Buffer `sb` (S_* offsets): quantum (6), ring offset (6), ring length (6), last (6), then the rings.
"""
from __future__ import annotations

import math

from numba import float64, int64, void

from sim_bridge.plant.kernels.kset import PLANT
from sim_bridge.plant.kernels.rk4 import B_HAS_SERVO, B_IDEAL, B_OUT, B_SERVO, B_SV, B_THR_HI, B_THR_LO, B_X

S_QUANTUM, S_RING_AT, S_RING_N, S_LAST, S_RINGS = 0, 6, 12, 18, 24
N_CHANNELS = 6
VALID_GAMMA, VALID_ALPHA, VALID_THETA = 4, 8, 32       # fcs.law.records


@PLANT.helper
def _measure(sb, x, xo, noise, row, count):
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


@PLANT.kernel(void(float64[::1], float64[::1], int64, float64[:, ::1], int64, int64))
def measure(sb, x, xo, noise, row, count):
    """One new sample of SensorModel.measure into sb[S_LAST:S_LAST+6] (CHANNELS order)."""
    _measure(sb, x, xo, noise, row, count)


@PLANT.kernel(void(float64[::1], float64[::1], float64[:, ::1], int64, int64, int64, float64, float64, int64))
def sample(b, sb, noise, row, count, new, e_c, t_c, valid):
    """PlantSim.sample's values into the integrator buffer's sample block b[B_OUT:B_OUT+8] (V, h, gamma,
    alpha, q, theta, applied elevator, applied throttle): the sensor model's (a new step measured first,
    when `new`; sb empty: no model, the truth), the channels the suite lacks zeroed, the actuators'
    positions (the servo's, or the command within its limit; ideal: the latched commands)."""
    o = B_OUT
    if sb.shape[0] > 0:
        if new:
            _measure(sb, b, B_X, noise, row, count)
        for c in range(N_CHANNELS):
            b[o + c] = sb[S_LAST + c]
    else:
        x = B_X
        b[o], b[o + 1], b[o + 2], b[o + 3], b[o + 4] = b[x], b[x + 1], b[x + 2], b[x + 3], b[x + 4]
        b[o + 5] = b[x + 3] + b[x + 2]
    if not valid & VALID_GAMMA:
        b[o + 2] = 0.0
    if not valid & VALID_ALPHA:
        b[o + 3] = 0.0
    if not valid & VALID_THETA:
        b[o + 5] = 0.0
    if b[B_IDEAL] != 0.0:
        b[o + 6], b[o + 7] = e_c, t_c
    else:
        if b[B_HAS_SERVO] != 0.0:
            b[o + 6] = b[B_SV]
        else:
            L = b[B_SERVO]
            b[o + 6] = min(max(e_c, -L), L)
        b[o + 7] = min(max(t_c, b[B_THR_LO]), b[B_THR_HI])
