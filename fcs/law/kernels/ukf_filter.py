"""The UKF estimator with compiled process and measurement functions: what filterpy calls in the correction.

`CompiledModelUKF` is fcs.law.estimation.ukf.UKFEstimator with `_coarse`, `_fx`, `_hx`, `_hx_theta` replaced
by the kernels of fcs.law.kernels.ukf_model (the same arithmetic; filterpy stays the filter: its sigma points,
unscented transform, predict and update are unchanged). The compiled flight computer keeps one as the
reference twin's estimator; its 1 kHz part runs in the cycle kernel (fcs.law.kernels.ukf_mean).
"""
from __future__ import annotations

import numpy as np

from fcs.law.estimation.onboard_model import (CBAR0_FT, CE0, CT_SLOPE, HALF_RHO_S, I0_SLUGFT2, M0_SLUG,
                                              MU_FT3_S2, R_EARTH_FT)
from fcs.law.estimation.ukf import UKFEstimator
from fcs.law.kernels.ukf_model import fx, heun, hx


class CompiledModelUKF(UKFEstimator):
    """UKFEstimator whose fx / hx are compiled kernels."""

    def __init__(self, cfg, auto_correct: bool = True) -> None:
        super().__init__(cfg, auto_correct)
        self._k_inv_tau = np.array(self._inv_tau)
        self._k_om = np.array([MU_FT3_S2, R_EARTH_FT, M0_SLUG, I0_SLUGFT2, CBAR0_FT, CE0, CT_SLOPE, HALF_RHO_S])
        self._k_src: tuple = (None, None)
        self._k_centre = np.zeros(10)
        self._k_fine = np.zeros(10)
        self._k_y, self._k_tmp, self._k_out = np.zeros(10), np.zeros(10), np.zeros(10)

    def _coarse(self, x: list, T_s: float) -> list:
        y = self._k_y
        heun(np.array(x, dtype=np.float64), T_s, self._fx_dE, self._fx_beta, self._k_inv_tau, self._k_om, y,
             self._k_tmp)
        return y.tolist()

    def _fx(self, s: np.ndarray, dt: float) -> np.ndarray:
        if self._k_src[0] is not self._fx_centre or self._k_src[1] is not self._fx_fine:   # new correction
            self._k_centre[:] = self._fx_centre
            self._k_fine[:] = self._fx_fine
            self._k_src = (self._fx_centre, self._fx_fine)
        out = self._k_out            # filterpy copies it into its sigma-point matrix at once
        fx(np.ascontiguousarray(s, dtype=np.float64), dt, self._fx_dE, self._fx_beta, self._k_centre, self._k_fine,
           self._k_inv_tau, self._k_om, self._k_y, self._k_tmp, out)
        return out

    def _hx(self, x: np.ndarray) -> np.ndarray:
        z = np.empty(3)              # filterpy keeps each one
        hx(np.ascontiguousarray(x, dtype=np.float64), False, self._delay_h, self._delay_theta, z)
        return z

    def _hx_theta(self, x: np.ndarray) -> np.ndarray:
        z = np.empty(4)
        hx(np.ascontiguousarray(x, dtype=np.float64), True, self._delay_h, self._delay_theta, z)
        return z
