"""Three-step adaptive dynamic surface controller for the flight-path angle, eqs (30)-(50).

Inputs per sample: gamma, theta_p = alpha + gamma, q [rad, rad/s], V [ft/s], the reference
y_r = gamma_d and its derivative [rad, rad/s]. Output: elevator deltaE [rad]. Four RBF networks
approximate g1^-1 f1 (33), g1^-1 (34), g3^-1 f3 (46) and g3^-1 (47), evaluated and adapted
together as one bank (fcs.law.control.rbf_bank); velocity enters them normalised by V_norm_fps. The first-order filters (38), (42) are discretised exactly
(z += (1 - exp(-dt/tau)) (xbar - z)); the weights by explicit Euler.

`frozen` stops all adaptation (safe mode); the filters keep running while samples come, so the transfer
back is bumpless. After a gap without samples (a sensor outage, a stall of the process) the filters are
stale: `restart_filters()` re-anchors them on the next sample, keeping the weights.
Block shape (fcs.law.control): `output(...)` is the elevator of this sample (nothing advances),
`advance(dE, adapt)` the update laws and filters by dt, `sync(n)` the n cycles missed since the last one
(the filters over the missed steps and the weights by n more Euler steps of their update laws), so (38),
(42), (53) keep the vehicle's time.

No kick after a gap. The filters' lag behind their inputs (x_bar - z = tau z', (53)) is the derivative
the next stage feeds forward: it must carry across a gap. Over missed steps each filter follows its
input extrapolated along the ramp it is tracking (for the discretised (38) with lag L = tau z' that ramp
rises k L / dt per second, k = 1 - exp(-dt/tau): z += span k L / dt leaves the next sample the same lag),
not the input held (which would bleed the lag away and make z' jump at the next sample); a restart sets
z = x_bar - L with the lag of the last step (not z = x_bar, z' = 0: in fig2 a re-seed 2 ms long made z2'
jump from -0.03 rad/s to 0, which through (41), (43) kicked the elevator by 3.3 deg).
"""
from __future__ import annotations

import math

import numpy as np

from fcs.law.config import DSCConfig
from fcs.law.control.rbf_bank import RBFBank


class DSCController:
    law = "paper"

    def __init__(self, cfg: DSCConfig, dt_s: float, elevator_trim_rad: float) -> None:
        self.cfg = cfg
        self.elevator_trim_rad = elevator_trim_rad
        self.dt_s = dt_s
        self.bank = RBFBank([cfg.gf1, cfg.g1, cfg.gf3, cfg.g3], dt_s)
        self.gf1, self.g1, self.gf3, self.g3 = self.bank.nets
        self._k2 = 1.0 - math.exp(-dt_s / cfg.tau2_s)
        self._k3 = 1.0 - math.exp(-dt_s / cfg.tau3_s)
        self.frozen = False
        self.started = False
        self.weights_loaded = False
        self.z2 = self.z3 = 0.0
        self.S1 = self.S2 = self.S3 = 0.0
        self.xbar2 = self.xbar3 = 0.0
        self.z2_dot = self.z3_dot = 0.0
        self._reanchor = False           # restart_filters(): the next output re-anchors z2, z3 on their lags
        self._lag2 = self._lag3 = 0.0
        # between output and advance (scratch of the cycle, not state): the networks' gf3, g3, y_r', and
        # the filters as the output used them (anchored at a start or after a gap)
        self._gf3 = self._g3 = self._y_r_dot = 0.0
        self._z2_now = self._z3_now = 0.0

    def _set_inputs(self, gamma: float, theta: float, q: float, V: float) -> None:
        """The bank's input vector: gf1 (gamma, theta, V), g1 (V), gf3 (gamma, theta, q, V), g3 (V)."""
        vn = V / self.cfg.V_norm_fps
        x = self.bank.x
        x[0] = gamma
        x[1] = theta
        x[2] = vn
        x[3] = vn
        x[4] = gamma
        x[5] = theta
        x[6] = q
        x[7] = vn
        x[8] = vn

    def sync(self, n_missed: int) -> None:
        """The n_missed steps since the last cycle: each filter along its input extrapolated at its own
        rate estimate (exact for (38), (42): the lag x_bar - z is kept), the weights by Euler steps."""
        if n_missed <= 0 or not self.started:
            return
        c, n = self.cfg, float(n_missed)
        self.z2 += n * self._k2 * c.tau2_s * self.z2_dot                                # (38), (53)
        self.z3 += n * self._k3 * c.tau3_s * self.z3_dot                                # (42)
        if not self.frozen:
            for _ in range(n_missed):
                self.bank.adapt()

    def _front(self, gamma: float, theta: float, q: float, V: float, y_r: float, y_r_dot: float) -> float:
        """What both laws' output begins with: the networks at this sample (the warm start of the weights
        on the first one, ERRATA E10), S1 (30); keeps gf3, g3 for (48) and y_r_dot for (37); returns
        x_bar2 (35)."""
        c = self.cfg
        self._set_inputs(gamma, theta, q, V)
        bank = self.bank
        bank.basis()
        if not self.started and c.weight_init == "trim" and not self.weights_loaded:
            # Warm start: weights that hold the present pitch and the trim elevator (ERRATA E10).
            self.gf1.set_min_norm_output(-theta)
            self.gf3.set_min_norm_output(-self.elevator_trim_rad)
        out = bank.outputs()
        gf1, g1 = float(out[0]), float(out[1])
        self._gf3, self._g3 = float(out[2]), float(out[3])
        S1 = self.S1 = gamma - y_r                                              # (30)
        self._y_r_dot = y_r_dot
        return -gf1 + g1 * y_r_dot - c.alpha1 * S1                              # (35)

    def _started_now(self) -> None:
        """The end of `advance`: the filters run (a re-anchor pending over a start waits a cycle)."""
        if self.started:
            self._reanchor = False
        self.started = True

    def output(self, gamma: float, theta: float, q: float, V: float, y_r: float, y_r_dot: float) -> float:
        """Elevator command dE [rad] for this sample, (48); the filters and weights are not advanced
        (`advance`). The first output after a (re)start anchors the filters on this sample."""
        c = self.cfg
        xbar2 = self._front(gamma, theta, q, V, y_r, y_r_dot)
        if not self.started:
            z2 = xbar2                                                          # (38) z2(0)
        elif self._reanchor:
            z2 = xbar2 - self._lag2                                             # (38) after a gap
        else:
            z2 = self.z2
        z2_dot = (xbar2 - z2) / c.tau2_s                                        # (53)
        S2 = theta - z2                                                         # (39)
        xbar3 = -c.alpha2 * S2 + z2_dot                                         # (41)
        if not self.started:
            z3 = xbar3                                                          # (42) z3(0)
        elif self._reanchor:
            z3 = xbar3 - self._lag3                                             # (42) after a gap
        else:
            z3 = self.z3
        z3_dot = (xbar3 - z3) / c.tau3_s
        S3 = q - z3                                                             # (43)
        self._z2_now, self._z3_now = z2, z3
        self.S2, self.S3 = S2, S3
        self.xbar2, self.xbar3 = xbar2, xbar3
        self.z2_dot, self.z3_dot = z2_dot, z3_dot
        return -self._gf3 + self._g3 * z3_dot - c.alpha3 * S3                   # (48)

    def advance(self, dE: float, adapt: bool = True) -> None:
        """The update laws (36), (37), (49), (50) and the filters (38), (42) by dt, after `output`; dE
        [rad] is the elevator sent (the paper's law does not use it), adapt=False holds the weights."""
        if adapt and not self.frozen:
            S1, S3 = self.S1, self.S3
            sc = self.bank.s
            sc[0] = S1                                                          # (36)
            sc[1] = -S1 * self._y_r_dot                                         # (37)
            sc[2] = S3                                                          # (49)
            sc[3] = -S3 * self.z3_dot                                           # (50)
            self.bank.adapt()
        z2, z3 = self._z2_now, self._z3_now
        self.z2 = z2 + self._k2 * (self.xbar2 - z2)                             # (38)
        self.z3 = z3 + self._k3 * (self.xbar3 - z3)                             # (42)
        self._started_now()

    def state(self) -> dict:
        """Adaptive state for a checkpoint: the four networks' weights and the filter states."""
        d = {f"theta_{k}": n.theta.copy() for k, n in self.networks().items()}
        d.update(z2=self.z2, z3=self.z3, started=float(self.started))
        return d

    def set_state(self, d: dict, restart_filters: bool = True) -> None:
        """Restore the weights; with restart_filters the filters (38), (42) re-initialise from the next
        sample (z2(0) = xbar2(0), z3(0) = xbar3(0)) instead of continuing from a stale state, so a
        warm restart takes over from the live plant without a kick."""
        for k, n in self.networks().items():
            np.copyto(n.theta, d[f"theta_{k}"])
        self.z2, self.z3 = float(d["z2"]), float(d["z3"])
        self.started = not restart_filters and bool(d["started"])
        self.weights_loaded = True

    def restart_filters(self) -> None:
        """After a gap in which the controller did not run (safe mode): the filters (38), (42) re-anchor on
        the next sample with the lag they had (module docstring: no kick); the weights are kept (a
        controller that never ran keeps its warm start of the weights, ERRATA E10)."""
        if self.started:
            self._lag2, self._lag3 = self.cfg.tau2_s * self.z2_dot, self.cfg.tau3_s * self.z3_dot   # (53)
            self._reanchor = True

    def networks(self) -> dict:
        return {"gf1": self.gf1, "g1": self.g1, "gf3": self.gf3, "g3": self.g3}
