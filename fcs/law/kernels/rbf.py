"""Compiled RBF banks of eq (27): several networks evaluated and adapted together (fcs.law.control.rbf_bank).

A bank lives in the buffer (fcs.law.kernels.layout): a descriptor at `d` (BANK_HEAD: networks, rows,
inputs and the offsets of its arrays x, xi, theta, out, s; then BANK_NET per network: dims, centres per
dimension, first input, first row, 1/(2 sigma^2), 1/(sqrt(2 pi) sigma), dt Gamma, 1 - dt Gamma eta,
offset of the axis values, their spacing D, Q below), its arrays after it.

The basis. The centres are an even grid, so each Gaussian is a product over the dimensions:
    psi_j = exp(-||x - zeta_j||^2 / (2 sigma^2)) / (sqrt(2 pi) sigma)
          = 1/(sqrt(2 pi) sigma) * prod_i exp(-(x_i - zeta_j,i)^2 / (2 sigma^2)),
expanded over the grid in the reference's centre order (itertools.product: the first dimension slowest).
The factors of one dimension, g_c = exp(-(x - z_c)^2 k) on axis values z_c = z_0 + c D, are a
recurrence: g_c+1 = g_c r_c, r_c+1 = r_c Q with r_0 = exp((2 D (x - z_0) - D^2) k) and the constant
Q = exp(-2 D^2 k): two exps per dimension whatever the centres (the DSC's four networks: 18 exps
instead of 118; an exp is most of a network's cost). Where g_0 would underflow or r_0 overflow (an
input far outside the grid) the factors are computed one by one. The reference evaluates the same
psi_j from the expanded square (zeta.x / sigma^2 - ...) with numpy's BLAS: the two agree to rounding
(about 1e-15 relative), not to the bit. Outputs theta_b^T xi_b and the update laws theta_b += dt Gamma_b (s_b xi_b - eta_b theta_b) are
the reference's, per network, in row order.
"""
from __future__ import annotations

import math

from fcs.law.kernels.kset import LAW
from fcs.law.kernels.layout import BANK_HEAD, BANK_NET


@LAW.helper
def set_inputs(b, d, values):
    """The bank's input vector x (each network's inputs a slice of it, in order) from a tuple."""
    x = int(b[d + 3])
    for i in range(len(values)):
        b[x + i] = values[i]


@LAW.helper
def _factors(b, fac, axis, m, xv, inv2s2, D, Q):
    """b[fac + c] = exp(-(xv - z_c)^2 inv2s2) for the m axis values z_c at b[axis] (module docstring)."""
    dz = xv - b[axis]
    g = math.exp(-(dz * dz) * inv2s2)
    if m >= 3:
        r = math.exp((2.0 * D * dz - D * D) * inv2s2)
        if g > 1e-280 and r < 1e280:
            b[fac] = g
            for c in range(1, m):
                g *= r
                r *= Q
                b[fac + c] = g
            return
    b[fac] = g
    for c in range(1, m):
        dz = xv - b[axis + c]
        b[fac + c] = math.exp(-(dz * dz) * inv2s2)


@LAW.helper
def basis(b, d):
    """xi of every network of the bank at d for its inputs x (eq 27)."""
    x0, xi0 = int(b[d + 3]), int(b[d + 4])
    for k in range(int(b[d])):
        n = d + BANK_HEAD + BANK_NET * k
        dims, m, col, row = int(b[n]), int(b[n + 1]), int(b[n + 2]), xi0 + int(b[n + 3])
        inv2s2, axis, D, Q = b[n + 4], int(b[n + 8]), b[n + 9], b[n + 10]
        fac = axis + m                      # m scratch values after the axis values
        b[row] = b[n + 5]                   # 1/(sqrt(2 pi) sigma)
        size = 1
        for i in range(dims):
            xv = b[x0 + col + i]
            _factors(b, fac, axis, m, xv, inv2s2, D, Q)
            for p in range(size - 1, -1, -1):
                v = b[row + p]
                for c in range(m - 1, -1, -1):
                    b[row + p * m + c] = v * b[fac + c]
            size *= m


@LAW.helper
def outputs(b, d):
    """theta_b^T xi_b of every network, into the bank's out (four partial sums: no chain of dependent
    additions; the reference's BLAS has its own order, both agree to rounding)."""
    xi0, th0, out0 = int(b[d + 4]), int(b[d + 5]), int(b[d + 6])
    for k in range(int(b[d])):
        n = d + BANK_HEAD + BANK_NET * k
        row, size = int(b[n + 3]), int(b[n + 1]) ** int(b[n])
        a0 = a1 = a2 = a3 = 0.0
        t, x = th0 + row, xi0 + row
        j = 0
        while j + 4 <= size:
            a0 += b[t + j] * b[x + j]
            a1 += b[t + j + 1] * b[x + j + 1]
            a2 += b[t + j + 2] * b[x + j + 2]
            a3 += b[t + j + 3] * b[x + j + 3]
            j += 4
        while j < size:
            a0 += b[t + j] * b[x + j]
            j += 1
        b[out0 + k] = (a0 + a1) + (a2 + a3)


@LAW.helper
def adapt(b, d):
    """theta_b = theta_b (1 - dt Gamma_b eta_b) + (s_b xi_b) dt Gamma_b for every network (explicit Euler)."""
    xi0, th0, s0 = int(b[d + 4]), int(b[d + 5]), int(b[d + 7])
    for k in range(int(b[d])):
        n = d + BANK_HEAD + BANK_NET * k
        row, size = int(b[n + 3]), int(b[n + 1]) ** int(b[n])
        s, gain, decay = b[s0 + k], b[n + 6], b[n + 7]
        for j in range(row, row + size):
            b[th0 + j] = b[th0 + j] * decay + (s * b[xi0 + j]) * gain


@LAW.helper
def set_min_norm_output(b, d, k, target):
    """Network k: the smallest-norm theta with theta^T xi = target for the present basis (warm start)."""
    xi0, th0 = int(b[d + 4]), int(b[d + 5])
    n = d + BANK_HEAD + BANK_NET * k
    row, size = int(b[n + 3]), int(b[n + 1]) ** int(b[n])
    xx = 0.0
    for j in range(row, row + size):
        xx += b[xi0 + j] * b[xi0 + j]
    f = target / xx
    for j in range(row, row + size):
        b[th0 + j] = b[xi0 + j] * f
