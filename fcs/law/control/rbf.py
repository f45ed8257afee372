"""The centres of the Gaussian RBF networks of eq (27): an even grid over [lo, hi]^dims.

The networks themselves are evaluated and adapted together in `fcs.law.control.rbf_bank.RBFBank`;
the tests check the bank against a single-network reference written from (27) directly
(tests/support/rbf_reference.py).
"""
from __future__ import annotations

import itertools

import numpy as np


def grid_centres(dims: int, per_dim: int, lo: float, hi: float) -> np.ndarray:
    """Centres on an even grid over [lo, hi]^dims, shape (per_dim**dims, dims)."""
    axis = np.linspace(lo, hi, per_dim) if per_dim > 1 else np.array([(lo + hi) / 2])
    return np.array(list(itertools.product(axis, repeat=dims)), dtype=float)
