"""Blocks of the cycle as entry points of their own, for `hsv bench` (each measured as one compiled call
from Python, as the reference's block is one Python call): the SMO's step, the UKF's 1 kHz step. The
cycle itself (fcs.law.kernels.cycle) calls the same helpers inline.
"""
from __future__ import annotations

from numba import float64, int64, void

from fcs.law.kernels import smo, ukf_mean
from fcs.law.kernels.kset import LAW


@LAW.kernel(void(float64[::1], float64, float64, float64, float64, float64, float64))
def observer_step(b, V, h, q, dE, beta, dt):
    """One step of the flight computer's SMO (model or NN form): smo._SMOBase.advance."""
    smo.observer_advance(b, V, h, q, dE, beta, dt, True)


@LAW.kernel(int64(float64[::1], int64, int64, float64, float64, float64, float64, float64, float64, float64,
                  float64, float64, float64, float64))
def ukf_step(b, step, valid, V, h, g, a, q, th, e, thr, dE, throttle, dt):
    """The UKF's 1 kHz part of a cycle on time (UKFEstimator.output, then advance): 1 if it re-initialised."""
    ukf_mean.ukf_output(b, valid, V, h, g, a, q, th, e, thr, 0)
    return 1 if ukf_mean.ukf_advance(b, step, valid, V, h, g, a, q, th, e, thr, dE, throttle, dt, 0, True) else 0
