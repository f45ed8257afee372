"""Limit-aware dynamic surface controller: the DSC of (30)-(50) as command-filtered backstepping.

The surfaces, virtual controls and networks are the paper's ((30), (35), (39), (41), (43), (48)),
with three changes for a real airframe (limited, lagging elevator; noisy, estimated states):

1. Command filters. The first-order 5 ms filters (38), (42) differentiate x_bar2, x_bar3 at 200 rad/s:
   an estimate whose slope changes (a UKF correction) becomes an elevator spike (a 0.1 deg/s change of
   gamma^' is about 60 deg). They become limited second-order filters (fcs.law.control.limited_filter):
       (z2, z2')  = F2(x_bar2): wn2, zeta, |z2'| <= theta_rate_limit          (pitch attitude command)
       (z3, z3')  = F3(x_bar3): wn3, zeta, |z3| <= q_limit, |z3'| <= q_rate_limit  (pitch-rate command)
   z2' and z3' replace (53) in (41) and (48).
2. Compensated tracking errors (Farrell, Polycarpou, Sharma and Dong, "Command filtered backstepping",
   IEEE TAC 54(6), 2009): what the filters and the actuator limits take away is integrated into
       xi3' = -alpha3 g3 xi3 + g3 (dE - u0)
       xi2' = -alpha2 xi2 + (z3 - x_bar3) + xi3
       xi1' = -alpha1 g1 xi1 + g1 (z2 - x_bar2) + g1 xi2
   (g1, g3: the nominal g1(V), g3(V) of (26) at the trim speed; u0 the law's elevator (48), dE the
   command actually sent: faded, rate- and position-limited by the flight computer), and the update
   laws (36), (37), (49), (50) use v_i = S_i - xi_i instead of S_i. Then v obeys the error dynamics
   (54)-(56) without the limits' effect, so the networks do not wind up while the elevator saturates;
   the xi decay once it is free again (eigenvalues -alpha1 g1, -alpha2, -alpha3 g3).
3. The block shape of every law block (fcs.law.control): `output` (the law's elevator u0 for this cycle,
   nothing advances) and, once the flight computer has faded and limited it, `advance(dE, adapt)`
   (compensation, update laws, filters).
Time base: `sync(n)` brings filters, xi and weights over missed cycles: xi and weights with
their drives held, each filter along its input extrapolated at its own rate (x += span x', x' and the
lag x_bar - x kept); after a gap `restart_filters()` re-anchors each filter on the next sample with the
lag and rate it had (as the paper law's, fcs.law.control.dsc: no kick).
Units: rad, rad/s, rad/s^2, s.
"""
from __future__ import annotations

from fcs.law.config import DSCConfig
from fcs.law.control.dsc import DSCController
from fcs.law.control.limited_filter import LimitedFilter


class LimitAwareDSC(DSCController):
    law = "limit-aware"

    def __init__(self, cfg: DSCConfig, dt_s: float, elevator_trim_rad: float, g1_nominal: float,
                 g3_nominal: float) -> None:
        super().__init__(cfg, dt_s, elevator_trim_rad)
        cf = cfg.cf
        self.f2 = LimitedFilter(cf.wn2_radps, cf.zeta, dt_s, rate=cf.theta_rate_limit_radps)
        self.f3 = LimitedFilter(cf.wn3_radps, cf.zeta, dt_s, magnitude=cf.q_limit_radps, rate=cf.q_rate_limit_radps2)
        self.g1n, self.g3n = g1_nominal, g3_nominal
        self._compensate = cf.compensate
        # xi_i' = m_i xi_i + ...: m = -alpha1 g1, -alpha2, -alpha3 g3 [1/s] (item 2)
        self._m1, self._m2, self._m3 = -cfg.alpha1 * g1_nominal, -cfg.alpha2, -cfg.alpha3 * g3_nominal
        self.xi1 = self.xi2 = self.xi3 = 0.0
        self.u0 = elevator_trim_rad
        self._y_r_dot = 0.0
        self._drive = [0.0, 0.0, 0.0]     # dE - u0, z3 - x_bar3, z2 - x_bar2 of the last commit

    def sync(self, n_missed: int) -> None:
        """The n_missed cycles since the last one: xi and weights with their drives held, F2, F3 along
        their inputs' ramps (module docstring, time base)."""
        if n_missed <= 0 or not self.started:
            return
        for _ in range(n_missed):
            self._integrate_xi()
            if not self.frozen:
                self.bank.adapt()
        span = n_missed * self.dt_s
        for f in (self.f2, self.f3):                   # along the input's ramp at the filter's rate
            f.x += span * f.x_dot

    def restart_filters(self) -> None:
        """Re-anchor F2, F3 on the next sample with the lag and the rate they had (no kick)."""
        if self.started:      # the lags the last output saw (z2, z3: the filters before that cycle's advance)
            self._lag2, self._lag3 = self.xbar2 - self.z2, self.xbar3 - self.z3
            self._reanchor = True

    def output(self, gamma: float, theta: float, q: float, V: float, y_r: float, y_r_dot: float) -> float:
        """The law's elevator u0 [rad] for this cycle ((48) with the filtered virtual controls); F2, F3 as
        this output sees them (anchored at a start or after a gap) are z2, z2', z3, z3'."""
        c = self.cfg
        xbar2 = self._front(gamma, theta, q, V, y_r, y_r_dot)
        f2, f3 = self.f2, self.f3
        if not self.started:
            z2, z2_dot = f2.at_rest(xbar2), 0.0
        elif self._reanchor:
            z2, z2_dot = xbar2 - self._lag2, f2.x_dot                           # after a gap: its lag, its rate
        else:
            z2, z2_dot = f2.x, f2.x_dot                                         # F2 replaces (38), (53)
        S2 = theta - z2                                                         # (39)
        xbar3 = -c.alpha2 * S2 + z2_dot                                         # (41)
        if not self.started:
            z3, z3_dot = f3.at_rest(xbar3), 0.0
        elif self._reanchor:
            M = f3.M
            z3, z3_dot = min(M, max(-M, xbar3 - self._lag3)), f3.x_dot
        else:
            z3, z3_dot = f3.x, f3.x_dot                                         # F3 replaces (42)
        S3 = q - z3                                                             # (43)
        u0 = -self._gf3 + self._g3 * z3_dot - c.alpha3 * S3                     # (48)
        self.S2, self.S3 = S2, S3
        self.xbar2, self.xbar3 = xbar2, xbar3
        self.z2, self.z3 = z2, z3
        self.z2_dot, self.z3_dot = z2_dot, z3_dot
        self.u0 = u0
        return u0

    def advance(self, dE: float, adapt: bool = True) -> None:
        """dE [rad]: the elevator actually commanded this cycle. Compensation, update laws, filters
        (the three steps of `_integrate_xi` and `LimitedFilter.advance`, inlined for the 1 kHz path)."""
        f = self.f2                  # the filters from where this cycle's output saw them
        f.x, f.x_dot = self.z2, self.z2_dot
        f = self.f3
        f.x, f.x_dot = self.z3, self.z3_dot
        xbar2, xbar3 = self.xbar2, self.xbar3
        d = self._drive
        d0, d1, d2 = dE - self.u0, self.z3 - xbar3, self.z2 - xbar2
        d[0], d[1], d[2] = d0, d1, d2
        xi1, xi2, xi3 = self.xi1, self.xi2, self.xi3
        sc = self.bank.s
        if adapt and not self.frozen:
            if self._compensate:
                v1, v3 = self.S1 - xi1, self.S3 - xi3
            else:
                v1, v3 = self.S1, self.S3
            sc[0] = v1                                                          # (36) with v1
            sc[1] = -v1 * self._y_r_dot                                         # (37)
            sc[2] = v3                                                          # (49) with v3
            sc[3] = -v3 * self.z3_dot                                           # (50)
            self.bank.adapt()
        else:
            sc[0] = sc[1] = sc[2] = sc[3] = 0.0     # missed cycles adapt with these (none while held)
        dt = self.dt_s
        self.xi3 = xi3 + dt * (self._m3 * xi3 + self.g3n * d0)                  # compensation, item 2
        self.xi2 = xi2 + dt * (self._m2 * xi2 + d1 + xi3)
        self.xi1 = xi1 + dt * (self._m1 * xi1 + self.g1n * (d2 + xi2))
        f = self.f2                                                             # F2, one step
        R = f.R
        r = f.k_pos * (xbar2 - f.x)                  # (F2 has no magnitude limit)
        r = R if r > R else (-R if r < -R else r)
        f.x_dot += f.k_rate * (r - f.x_dot)
        f.x += dt * f.x_dot
        f = self.f3                                                             # F3, one step
        M, R = f.M, f.R
        u = M if xbar3 > M else (-M if xbar3 < -M else xbar3)
        r = f.k_pos * (u - f.x)
        r = R if r > R else (-R if r < -R else r)
        f.x_dot += f.k_rate * (r - f.x_dot)
        f.x += dt * f.x_dot
        self._started_now()

    def _integrate_xi(self) -> None:
        """One explicit-Euler step of the compensating signals (module docstring, item 2)."""
        dt, d = self.dt_s, self._drive
        xi1, xi2, xi3 = self.xi1, self.xi2, self.xi3
        self.xi3 = xi3 + dt * (self._m3 * xi3 + self.g3n * d[0])
        self.xi2 = xi2 + dt * (self._m2 * xi2 + d[1] + xi3)
        self.xi1 = xi1 + dt * (self._m1 * xi1 + self.g1n * (d[2] + xi2))

    def state(self) -> dict:
        d = super().state()
        d.update(xi1=self.xi1, xi2=self.xi2, xi3=self.xi3, u0=self.u0, y_r_dot=self._y_r_dot,
                 f2=[self.f2.x, self.f2.x_dot], f3=[self.f3.x, self.f3.x_dot], drive=list(self._drive),
                 xbar2=self.xbar2, xbar3=self.xbar3)
        return d

    def set_state(self, d: dict, restart_filters: bool = True) -> None:
        super().set_state(d, restart_filters)
        self.xi1 = float(d.get("xi1", 0.0))
        self.xi2 = float(d.get("xi2", 0.0))
        self.xi3 = float(d.get("xi3", 0.0))
        if not restart_filters and "f2" in d:   # a standby taking the active lane's state: continue exactly
            self.f2.x, self.f2.x_dot = (float(v) for v in d["f2"])
            self.f3.x, self.f3.x_dot = (float(v) for v in d["f3"])
            self.u0, self._y_r_dot = float(d["u0"]), float(d["y_r_dot"])
            self._drive[:] = [float(v) for v in d["drive"]]
            self.xbar2, self.xbar3 = float(d["xbar2"]), float(d["xbar3"])
