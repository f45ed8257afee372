"""Magnitude- and rate-limited second-order command filter, and the elevator's position/rate limiter.

`LimitedFilter` (command-filtered backstepping, Farrell, Polycarpou, Sharma and Dong, IEEE TAC 2009,
section III): input x_c0, outputs x_c and its derivative x_c' (no analytic differentiation):

    u    = clamp(x_c0, -M, M)                       magnitude limit
    r    = clamp(wn / (2 zeta) (u - x_c), -R, R)    rate limit
    x_c' = r_f,   r_f' = 2 zeta wn (r - r_f)

unsaturated x_c'' = wn^2 (x_c0 - x_c) - 2 zeta wn x_c', i.e. wn^2 / (s^2 + 2 zeta wn s + wn^2).
Discretised at the loop step: r_f relaxes exactly towards r over dt (|r_f| <= R holds exactly), x_c
integrates r_f (explicit Euler; wn dt <= 0.5 is checked by fcs.law.config). Units are the caller's.

`ElevatorLimiter`: the command the flight computer sends, within +-L and moving at most R dt per
elapsed cycle (rad, rad/s); inf limits pass the command through unchanged. Both have the law blocks'
shape (fcs.law.control): the output (x_c, x_c'; the limited command), then `advance`.
"""
from __future__ import annotations

import math


class LimitedFilter:
    __slots__ = ("M", "R", "k_pos", "k_rate", "dt_s", "x", "x_dot")

    def __init__(self, wn_radps: float, zeta: float, dt_s: float, magnitude: float = math.inf,
                 rate: float = math.inf) -> None:
        if not (wn_radps > 0 and zeta > 0 and dt_s > 0 and magnitude > 0 and rate > 0):
            raise ValueError("LimitedFilter: wn, zeta, dt, magnitude and rate must be positive")
        self.M, self.R, self.dt_s = magnitude, rate, dt_s
        self.k_pos = wn_radps / (2.0 * zeta)
        self.k_rate = 1.0 - math.exp(-2.0 * zeta * wn_radps * dt_s)
        self.x = 0.0
        self.x_dot = 0.0

    def at_rest(self, x0: float) -> float:
        """Where the filter rests for an input x0: x0 within the magnitude limit."""
        M = self.M
        return M if x0 > M else (-M if x0 < -M else x0)

    def reset(self, x0: float) -> None:
        """At rest at x0 (within the magnitude limit)."""
        self.x = self.at_rest(x0)
        self.x_dot = 0.0

    def advance(self, x_c0: float) -> None:
        """One loop step with the input x_c0 held."""
        M, R = self.M, self.R
        u = M if x_c0 > M else (-M if x_c0 < -M else x_c0)
        r = self.k_pos * (u - self.x)
        r = R if r > R else (-R if r < -R else r)
        self.x_dot += self.k_rate * (r - self.x_dot)
        self.x += self.dt_s * self.x_dot


class ElevatorLimiter:
    """Position limit L [rad] and rate limit R [rad/s] on the commanded elevator."""

    __slots__ = ("L", "R_step", "last")

    def __init__(self, limit_rad: float, rate_radps: float, dt_s: float, start_rad: float) -> None:
        self.L = limit_rad
        self.R_step = rate_radps * dt_s
        self.last = start_rad

    def output(self, u_rad: float, n_elapsed: int = 1) -> float:
        """u within the limits, moved from the last command by at most n_elapsed R dt."""
        step = self.R_step * n_elapsed
        lo, hi = self.last - step, self.last + step
        u = hi if u_rad > hi else (lo if u_rad < lo else u_rad)
        L = self.L
        return L if u > L else (-L if u < -L else u)

    def advance(self, sent_rad: float) -> None:
        """The command sent this cycle [rad]: where the next cycle's rate limit starts."""
        self.last = sent_rad
