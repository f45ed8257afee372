"""The UKF estimator with compiled process and measurement functions: what filterpy calls in the correction.

`CompiledModelUKF` is fcs.law.estimation.ukf.UKFEstimator with `_coarse`, `_fx`, `_hx`, `_hx_theta` and
`_healthy` replaced by the kernels of fcs.law.kernels.ukf_model (the same arithmetic; filterpy stays the filter: its sigma points,
unscented transform, predict and update are unchanged). The compiled flight computer keeps one as the
reference twin's estimator; its 1 kHz part runs in the cycle kernel (fcs.law.kernels.ukf_mean).
"""
from __future__ import annotations

import numpy as np

from fcs.law.estimation.onboard_model import (CBAR0_FT, CE0, CT_SLOPE, HALF_RHO_S, I0_SLUGFT2, M0_SLUG,
                                              MU_FT3_S2, R_EARTH_FT)
from fcs.law.estimation.ukf import UKFEstimator
from fcs.law.kernels.ukf_model import (N_WORK, W_CENTRE, W_FINE, W_INV_TAU, W_OM, W_OUT, W_Y, fx, heun,
                                       healthy, hx)


class CompiledModelUKF(UKFEstimator):
    """UKFEstimator whose fx / hx are compiled kernels."""

    def __init__(self, cfg, auto_correct: bool = True) -> None:
        super().__init__(cfg, auto_correct)
        w = self._k_w = np.zeros(N_WORK)              # fcs.law.kernels.ukf_model's work array
        w[W_INV_TAU:W_INV_TAU + 5] = self._inv_tau
        w[W_OM:W_OM + 8] = (MU_FT3_S2, R_EARTH_FT, M0_SLUG, I0_SLUGFT2, CBAR0_FT, CE0, CT_SLOPE, HALF_RHO_S)
        self._k_y, self._k_out = w[W_Y:W_Y + 10], w[W_OUT:W_OUT + 10]
        self._k_src: tuple = (None, None)

    def _coarse(self, x: list, T_s: float) -> list:
        heun(np.array(x, dtype=np.float64), T_s, self._fx_dE, self._fx_beta, self._k_w)
        return self._k_y.tolist()

    def _fx(self, s: np.ndarray, dt: float) -> np.ndarray:
        w = self._k_w
        if self._k_src[0] is not self._fx_centre or self._k_src[1] is not self._fx_fine:   # new correction
            w[W_CENTRE:W_CENTRE + 10] = self._fx_centre
            w[W_FINE:W_FINE + 10] = self._fx_fine
            self._k_src = (self._fx_centre, self._fx_fine)
        fx(np.ascontiguousarray(s, dtype=np.float64), dt, self._fx_dE, self._fx_beta, w)
        return self._k_out           # filterpy copies it into its sigma-point matrix at once

    @staticmethod
    def _healthy(x: np.ndarray, P: np.ndarray) -> bool:
        return healthy(np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(P, dtype=np.float64))

    def _hx(self, x: np.ndarray) -> np.ndarray:
        z = np.empty(3)              # filterpy keeps each one
        hx(np.ascontiguousarray(x, dtype=np.float64), False, self._delay_h, self._delay_theta, z)
        return z

    def _hx_theta(self, x: np.ndarray) -> np.ndarray:
        z = np.empty(4)
        hx(np.ascontiguousarray(x, dtype=np.float64), True, self._delay_h, self._delay_theta, z)
        return z
