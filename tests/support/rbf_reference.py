"""One Gaussian RBF network theta^T xi(x) of eq (27), written directly: the reference the bank is checked against.

psi_j(x) = exp(-||x - zeta_j||^2 / (2 sigma^2)) / (sqrt(2 pi) sigma), centres zeta_j on an even grid of
`centres_per_dim` points per dimension over [lo, hi]^n; update law theta' = Gamma (s xi - eta theta) by
explicit Euler (`adapt(s, dt)`).
"""
import math

import numpy as np

from fcs.law.config import RBFConfig
from fcs.law.control.rbf import grid_centres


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
