"""Gaussian RBF network theta^T xi(x) of eq (27): one network, the reference implementation.

The controllers evaluate their networks together in an `fcs.law.control.rbf_bank.RBFBank` (fewer numpy
calls); the tests check the bank against this class, which follows (27) and the update laws directly.

psi_j(x) = exp(-||x - zeta_j||^2 / (2 sigma^2)) / (sqrt(2 pi) sigma), centres zeta_j on an even
grid of `centres_per_dim` points per dimension over [lo, hi]^n. Evaluation expands
||x - zeta||^2 = ||x||^2 - 2 zeta.x + ||zeta||^2 so that one matrix-vector product and one exp,
all into preallocated buffers (numpy `out=`), give the whole basis vector.

The update laws (36), (37), (49), (50) and those of section VI all have the form
theta' = Gamma (s xi - eta theta) with a scalar s; `adapt(s, dt)` integrates it by explicit Euler.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from fcs.law.config import RBFConfig


def grid_centres(dims: int, per_dim: int, lo: float, hi: float) -> np.ndarray:
    """Centres on an even grid over [lo, hi]^dims, shape (per_dim**dims, dims)."""
    axis = np.linspace(lo, hi, per_dim) if per_dim > 1 else np.array([(lo + hi) / 2])
    return np.array(list(itertools.product(axis, repeat=dims)), dtype=float)


class RBFNetwork:
    """theta^T xi(x) with adaptive weights theta; `x` is the preallocated input vector to fill."""

    def __init__(self, cfg: RBFConfig) -> None:
        self.cfg = cfg
        self.centres = grid_centres(cfg.dims, cfg.centres_per_dim, cfg.lo, cfg.hi)
        n = self.centres.shape[0]
        self.size = n
        inv2s2 = 1.0 / (2.0 * cfg.sigma ** 2)
        self._inv2s2 = inv2s2
        # exponent_j = (2 zeta_j.x - ||zeta_j||^2 - ||x||^2) / (2 sigma^2) + log(1/(sqrt(2 pi) sigma))
        self._c_scaled = np.ascontiguousarray(self.centres * (2.0 * inv2s2))
        self._c_offset = (np.sum(self.centres ** 2, axis=1) * inv2s2
                          + math.log(math.sqrt(2.0 * math.pi) * cfg.sigma))
        self.x = np.zeros(cfg.dims)
        self.xi = np.zeros(n)
        self.theta = np.zeros(n)
        self._tmp = np.zeros(n)
        self._gain = cfg.gain
        self._leak = cfg.leakage

    def basis(self) -> np.ndarray:
        """xi(x) for the current input self.x, into self.xi (eq 27)."""
        x = self.x
        np.dot(self._c_scaled, x, out=self._tmp)
        np.subtract(self._tmp, self._c_offset, out=self._tmp)
        np.subtract(self._tmp, float(np.dot(x, x)) * self._inv2s2, out=self._tmp)
        np.exp(self._tmp, out=self.xi)
        return self.xi

    def output(self) -> float:
        """theta^T xi for the basis last computed by `basis()`."""
        return float(np.dot(self.theta, self.xi))

    def evaluate(self) -> float:
        self.basis()
        return self.output()

    def adapt(self, s: float, dt_s: float) -> None:
        """theta += dt Gamma (s xi - eta theta), explicit Euler on the last basis vector."""
        np.multiply(self.theta, 1.0 - dt_s * self._gain * self._leak, out=self.theta)
        np.multiply(self.xi, dt_s * self._gain * s, out=self._tmp)
        np.add(self.theta, self._tmp, out=self.theta)

    def set_min_norm_output(self, target: float) -> None:
        """Smallest-norm theta with theta^T xi = target for the current basis (warm start)."""
        xx = float(np.dot(self.xi, self.xi))
        np.multiply(self.xi, target / xx, out=self.theta)

    def weight_norm(self) -> float:
        return float(np.sqrt(np.dot(self.theta, self.theta)))
