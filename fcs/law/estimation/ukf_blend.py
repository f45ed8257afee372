"""The UKF's output blend: each correction of the filter's mean reaches the output linearly.

The DSC differentiates gamma^ and alpha^ twice, so the output must have no steps: a correction
x_new - x_old of the output states (V, h, gamma, alpha, q) becomes an offset `off` subtracted from the
mean's output and taken down to zero in `steps` equal decrements, one per loop step (fcs.law.estimation.ukf).
Plain floats, preallocated; nothing allocated per step.
"""
from __future__ import annotations


class OutputBlend:
    __slots__ = ("off", "_dec", "ticks", "steps", "n")

    def __init__(self, n_out: int, steps: int) -> None:
        self.n = n_out
        self.steps = steps
        self.off = [0.0] * n_out          # offset still to blend in, per output state
        self._dec = [0.0] * n_out         # its decrement per loop step
        self.ticks = 0                    # loop steps left

    def clear(self) -> None:
        o = self.off
        for i in range(self.n):
            o[i] = 0.0
        self.ticks = 0

    def add(self, x_old, x_new) -> None:
        """A correction from x_old to x_new (the output states first) starts to blend in."""
        o, dec = self.off, self._dec
        for i in range(self.n):
            o[i] += x_new[i] - x_old[i]
            dec[i] = o[i] / self.steps
        self.ticks = self.steps

    def advance(self) -> None:
        """One loop step of the blend."""
        if self.ticks > 0:
            o, dec = self.off, self._dec
            self.ticks -= 1
            if self.ticks == 0:
                for i in range(self.n):
                    o[i] = 0.0
            else:
                for i in range(self.n):
                    o[i] -= dec[i]
