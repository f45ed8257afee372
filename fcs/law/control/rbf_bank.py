"""Several RBF networks of eq (27) evaluated and adapted together, for the 1 kHz hot path.

The DSC has four networks (33), (34), (46), (47) and the NN-form SMO two (97), (98); each costs
about 5 us in numpy call overhead alone, whatever its size. A bank stacks them: one input vector
(each network's inputs a slice of it), block matrices of scaled centres, and the exponent of every
basis function of every network from two matrix-vector products:

  exponent_j = (zeta_j . x_b) / sigma_b^2 - ||x_b||^2 / (2 sigma_b^2) - ||zeta_j||^2 / (2 sigma_b^2)
               - log(sqrt(2 pi) sigma_b)                      for centre j of network b,

so psi_j = exp(exponent_j) exactly as (27). The outputs theta_b^T xi_b of all networks are one
product with a block indicator matrix, and the update laws theta_b' = Gamma_b (s_b xi_b - eta_b theta_b)
one explicit-Euler step for all, with the scalars s_b set by the caller. Everything is preallocated;
a step is about a dozen numpy calls for all networks instead of eight per network.
`BankNet` is the per-network view (its theta, xi and x are slices of the bank's arrays).
"""
from __future__ import annotations

import math

import numpy as np

from fcs.law.config import RBFConfig
from fcs.law.control.rbf import grid_centres


class BankNet:
    """One network of a bank: theta, xi and x are views into the bank's arrays."""

    def __init__(self, bank: "RBFBank", index: int, rows: slice, cols: slice, cfg: RBFConfig) -> None:
        self.bank, self.index, self.cfg = bank, index, cfg
        self.theta = bank.theta[rows]
        self.xi = bank.xi[rows]
        self.x = bank.x[cols]
        self.size = rows.stop - rows.start
        self.centres = grid_centres(cfg.dims, cfg.centres_per_dim, cfg.lo, cfg.hi)

    def output(self) -> float:
        """theta^T xi of the bank's last `outputs()` call."""
        return float(self.bank.out[self.index])

    def set_min_norm_output(self, target: float) -> None:
        """Smallest-norm theta with theta^T xi = target for the current basis (warm start)."""
        xx = float(np.dot(self.xi, self.xi))
        np.multiply(self.xi, target / xx, out=self.theta)

    def weight_norm(self) -> float:
        return float(np.sqrt(np.dot(self.theta, self.theta)))


class RBFBank:
    def __init__(self, cfgs: list[RBFConfig], dt_s: float) -> None:
        sizes = [cfg.centres_per_dim ** cfg.dims for cfg in cfgs]
        n, d, nb = sum(sizes), sum(cfg.dims for cfg in cfgs), len(cfgs)
        self.x = np.zeros(d)
        self.xi = np.zeros(n)
        self.theta = np.zeros(n)
        self.out = np.zeros(nb)
        self.s = np.zeros(nb)               # update-law scalars s_b, set by the caller
        self._C = np.zeros((n, d))           # zeta_j / sigma_b^2 in network b's rows and columns
        self._S = np.zeros((n, d))           # 1 / (2 sigma_b^2) in the same places
        self._off = np.zeros(n)              # ||zeta_j||^2 / (2 sigma_b^2) + log(sqrt(2 pi) sigma_b)
        self._B = np.zeros((nb, n))          # block indicator
        dt_gain, decay = np.zeros(n), np.zeros(n)
        self.nets: list[BankNet] = []
        r = c = 0
        for b, cfg in enumerate(cfgs):
            rows, cols = slice(r, r + sizes[b]), slice(c, c + cfg.dims)
            z = grid_centres(cfg.dims, cfg.centres_per_dim, cfg.lo, cfg.hi)
            inv2s2 = 1.0 / (2.0 * cfg.sigma ** 2)
            self._C[rows, cols] = z * (2.0 * inv2s2)
            self._S[rows, cols] = inv2s2
            self._off[rows] = np.sum(z ** 2, axis=1) * inv2s2 + math.log(math.sqrt(2.0 * math.pi) * cfg.sigma)
            self._B[b, rows] = 1.0
            dt_gain[rows] = dt_s * cfg.gain
            decay[rows] = 1.0 - dt_s * cfg.gain * cfg.leakage
            self.nets.append(BankNet(self, b, rows, cols, cfg))
            r, c = r + sizes[b], c + cfg.dims
        self._BT = np.ascontiguousarray(self._B.T)
        self._dt_gain, self._decay = dt_gain, decay
        self._x2 = np.zeros(d)
        self._t1, self._t2, self._sfull = np.zeros(n), np.zeros(n), np.zeros(n)

    def basis(self) -> None:
        """xi of every network for the present inputs self.x (eq 27)."""
        np.multiply(self.x, self.x, out=self._x2)
        np.dot(self._C, self.x, out=self._t1)
        np.dot(self._S, self._x2, out=self._t2)
        np.subtract(self._t1, self._t2, out=self._t1)
        np.subtract(self._t1, self._off, out=self._t1)
        np.exp(self._t1, out=self.xi)

    def outputs(self) -> np.ndarray:
        """theta_b^T xi_b of every network, into self.out."""
        np.multiply(self.theta, self.xi, out=self._t1)
        np.dot(self._B, self._t1, out=self.out)
        return self.out

    def adapt(self) -> None:
        """theta_b += dt Gamma_b (s_b xi_b - eta_b theta_b) for every network, s_b from self.s."""
        np.dot(self._BT, self.s, out=self._sfull)
        np.multiply(self._sfull, self.xi, out=self._t1)
        np.multiply(self._t1, self._dt_gain, out=self._t1)
        np.multiply(self.theta, self._decay, out=self.theta)
        np.add(self.theta, self._t1, out=self.theta)
