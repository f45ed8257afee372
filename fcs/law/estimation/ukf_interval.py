"""The UKF's correction interval: what the 1 kHz loop gathers between two 50 Hz corrections.

Each loop step adds the residuals of its sample against the propagated mean (V, h, q and, when the
INS pitch is there, theta) and the commands it propagated with; `correct` then updates with the
averaged residual (R divided by the count) and predicts with the averaged commands. Plain floats,
no allocation per step.
"""
from __future__ import annotations

import math

from fcs.law.estimation.ukf_model import IX_ALPHA, IX_BGYRO, IX_BTH, IX_GAMMA, IX_H, IX_Q, IX_V
from fcs.law.records import VALID_THETA, SensorSample


class CorrectionInterval:
    """Residual sums [V ft/s, h ft, q rad/s, theta rad], their counts, and the command sums."""

    __slots__ = ("res", "n_res", "n_theta", "n_prop", "sum_dE", "sum_beta", "delay_h_s", "delay_theta_s")

    def __init__(self, delay_h_s: float, delay_theta_s: float) -> None:
        self.res = [0.0] * 4
        self.delay_h_s, self.delay_theta_s = delay_h_s, delay_theta_s
        self.clear()

    def clear(self) -> None:
        r = self.res
        r[0] = r[1] = r[2] = r[3] = 0.0
        self.n_res = self.n_theta = self.n_prop = 0
        self.sum_dE = self.sum_beta = 0.0

    def add_sample(self, s: SensorSample, x: list, d, age_s: float = 0.0) -> None:
        """Residuals of sample `s` against the mean x; age_s > 0: the sample is that much older than the
        mean, which is taken back along its last derivative d (V, q) or by a longer delay (h, theta)."""
        r = self.res
        back_V, back_q = (age_s * d[IX_V], age_s * d[IX_Q]) if age_s else (0.0, 0.0)
        r[0] += s.V_fps - (x[IX_V] - back_V)
        r[1] += s.h_ft - (x[IX_H] - (self.delay_h_s + age_s) * x[IX_V] * math.sin(x[IX_GAMMA]))
        r[2] += s.q_radps - (x[IX_Q] - back_q + x[IX_BGYRO])
        self.n_res += 1
        if s.valid & VALID_THETA:
            r[3] += s.theta_rad - (x[IX_GAMMA] + x[IX_ALPHA] + x[IX_BTH] - (self.delay_theta_s + age_s) * x[IX_Q])
            self.n_theta += 1

    def add_step(self, dE: float, beta: float) -> None:
        """One loop step propagated with elevator dE [rad] and engine state beta."""
        self.sum_dE += dE
        self.sum_beta += beta
        self.n_prop += 1
