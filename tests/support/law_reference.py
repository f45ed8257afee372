"""Independent references for the law unit tests (tests/fcs/law/test_dsc.py, test_smo.py).

Written from the paper's printed equations, not from fcs: the Gaussian basis of eq (27) computed
directly, the even grid of centres, the sigma-modified update law by explicit Euler, and the paper's
constants typed in again. Nothing here imports the project.
"""
from __future__ import annotations

import math

import numpy as np


def even_grid(dims: int, per_dim: int, lo: float, hi: float) -> np.ndarray:
    """Centres evenly spaced over [lo, hi]^dims, shape (per_dim**dims, dims), first axis slowest."""
    axis = np.linspace(lo, hi, per_dim)
    mesh = np.meshgrid(*([axis] * dims), indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def gaussian_basis(x, centres: np.ndarray, sigma: float) -> np.ndarray:
    """xi(x): psi_j = exp(-||x - zeta_j||^2 / (2 sigma^2)) / (sqrt(2 pi) sigma), eq (27)."""
    d2 = np.sum((np.asarray(x, dtype=float) - centres) ** 2, axis=1)
    return np.exp(-d2 / (2.0 * sigma * sigma)) / (math.sqrt(2.0 * math.pi) * sigma)


class RefNet:
    """theta^T xi(x) with theta' = Gamma (s xi - eta theta) (explicit Euler), from its paper values."""

    def __init__(self, dims: int, per_dim: int, lo: float, hi: float, sigma: float, gain: float,
                 leak: float) -> None:
        self.centres = even_grid(dims, per_dim, lo, hi)
        self.sigma, self.gain, self.leak = sigma, gain, leak
        self.theta = np.zeros(len(self.centres))
        self.xi = np.zeros(len(self.centres))

    def basis(self, x) -> np.ndarray:
        self.xi = gaussian_basis(x, self.centres, self.sigma)
        return self.xi

    def out(self) -> float:
        return float(np.sum(self.theta * self.xi))

    def min_norm(self, target: float) -> None:
        """The least-norm theta with theta^T xi = target (least squares on the 1 x N system)."""
        sol, *_ = np.linalg.lstsq(self.xi[None, :], np.array([target]), rcond=None)
        self.theta = sol

    def euler(self, s: float, dt: float) -> None:
        self.theta = self.theta + dt * self.gain * (s * self.xi - self.leak * self.theta)


def sat(e: float) -> float:
    """The boundary-layer saturation of section VI."""
    if e > 1.0:
        return 1.0
    if e < -1.0:
        return -1.0
    return e
