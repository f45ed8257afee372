"""One cycle of a law block used alone: its output, then its advance (the flight computer's order,
fcs.law.control's block shape), for the tests that drive one block."""
from __future__ import annotations


def dsc_step(c, gamma, theta, q, V, y_r, y_r_dot, sent=None, adapt=True):
    """A DSC's elevator for the sample, then its advance with `sent` (the law's own elevator if None)."""
    dE = c.output(gamma, theta, q, V, y_r, y_r_dot)
    c.advance(dE if sent is None else sent, adapt)
    return dE


def pi_step(pi, V_d_fps, V_fps, dt_s):
    """The PI's throttle for the sample, then its integrator over dt_s."""
    u = pi.output(V_d_fps, V_fps)
    pi.advance(dt_s)
    return u


def limit(lim, u_rad, n_elapsed=1):
    """The elevator limiter's command for u, then sent."""
    u = lim.output(u_rad, n_elapsed)
    lim.advance(u)
    return u
