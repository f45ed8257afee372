"""Views of a compiled flight computer's buffer with the reference objects' names (for reading).

`BufferFields`: the entries of one reference object by name (fc.est, fc.pi, fc.h_filter, ...);
`NetView`: a network's weights and their norm (the telemetry's); `DSCView` / `EstimatorView`: what the
rest of the code asks of `fc.dsc` and `fc.estimator` (networks, the UKF's filterpy object and
counters, the estimator task's schedule).
"""
from __future__ import annotations

import numpy as np

from fcs.law.kernels.layout import ENTRIES, OFF

_SIZE = {e[0]: e[1] for e in ENTRIES}
_F64 = np.dtype(np.float64)


def counter(key: str, size: int = 1, cast=int) -> property:
    """A read-only property of an object with `_b` (the buffer): the entry `key` as `cast` (a list of
    them for a vector entry)."""
    at = OFF[key]
    if size == 1:
        return property(lambda self: cast(self._b[at]))
    return property(lambda self: [cast(v) for v in self._b[at:at + size]])


class BufferFields:
    """The buffer's entries `prefix.*` (layout.ENTRIES) by name: fc.pi.integral, fc.h_filter.y, ... (a
    float, or a view of a vector entry)."""

    def __init__(self, b: np.ndarray, prefix: str) -> None:
        self._b, self._mv, self._prefix = b, memoryview(b), prefix

    def __getattr__(self, name: str):
        if name in ("_b", "_mv", "_prefix") or name.startswith("__"):
            raise AttributeError(name)
        key = f"{self._prefix}.{name}"
        at = OFF.get(key)
        if at is None:
            raise AttributeError(f"{self._prefix} has no {name!r}")
        return self._mv[at] if _SIZE[key] == 1 else self._b[at:at + _SIZE[key]]


class NetView:
    """One network of a bank: its weights theta (a view of the buffer) and their norm."""

    def __init__(self, theta: np.ndarray) -> None:
        self.theta = theta

    def weight_norm(self) -> float:
        return float(np.sqrt(np.dot(self.theta, self.theta)))


def _nets(names, ref_bank, b: np.ndarray, arrays: dict) -> dict:
    at = arrays["theta"]
    out, row = {}, 0
    for name, net in zip(names, ref_bank.nets):
        out[name] = NetView(b[at + row:at + row + net.size])
        row += net.size
    return out


class DSCView(BufferFields):
    """`fc.dsc` of a compiled flight computer: its law's name, networks (also by name: fc.dsc.gf3) and
    the buffer's dsc.* entries (fc.dsc.z2, fc.dsc.xi1, ...)."""

    def __init__(self, ref_dsc, b: np.ndarray, arrays: dict) -> None:
        super().__init__(b, "dsc")
        self.law = ref_dsc.law
        self._nets = _nets(tuple(ref_dsc.networks()), ref_dsc.bank, b, arrays)
        for name, net in self._nets.items():
            setattr(self, name, net)

    def networks(self) -> dict:
        return dict(self._nets)


class EstimatorView(BufferFields):
    """`fc.estimator` of a compiled flight computer: the names, schedule, networks and counters of its
    estimator, the buffer's estimator.* entries (fc.estimator.xf, ...); for the UKF also filterpy's
    object (`ukf`, the reference twin's)."""

    def __init__(self, owner, ref_est, b: np.ndarray, arrays: dict | None) -> None:
        super().__init__(b, "estimator")
        self.owner = owner          # the compiled flight computer (its cycle runs this estimator)
        self._ref = ref_est
        self.name = ref_est.name
        self.required_valid = ref_est.required_valid
        self.correct_rate_hz = ref_est.correct_rate_hz
        self._is_ukf = ref_est.name == "ukf"
        self._period = ref_est.period_steps if self._is_ukf else 0
        self._nets = _nets(tuple(ref_est.networks()), ref_est.obs.bank, b, arrays) if arrays is not None else {}
        self._work = None
        if self._is_ukf:
            from fcs.law.kernels.ukf_correct import CorrectionWork, ukf_correct
            self._work, self._ukf_correct = CorrectionWork(ref_est), ukf_correct

    def networks(self) -> dict:
        return dict(self._nets)

    @property
    def frozen(self) -> bool:
        return self._mv[OFF["estimator.frozen"]] != 0.0

    @property
    def correction_due(self) -> bool:
        return self._is_ukf and self._mv[OFF["estimator._iv.n_prop"]] >= self._period

    def correct(self, tick: int) -> bool:
        """The slow task: UKFEstimator.correct compiled (fcs.law.kernels.ukf_correct), on the buffer
        and on filterpy's x and P of the reference twin's filter (in place; nothing allocated)."""
        ref, k = self._ref, self._work
        ukf = ref.ukf
        x, P = ukf.x, ukf.P
        if not (x.dtype == _F64 and x.flags.c_contiguous and x.ndim == 1):
            x = ukf.x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
        if not (P.dtype == _F64 and P.flags.c_contiguous):
            P = ukf.P = np.ascontiguousarray(P, dtype=np.float64)
        rc = self._ukf_correct(self._b, x, P, k.P0, k.c, k.wm, k.wc, k.w, k.L, k.sig, k.sf, k.sh, k.S, k.w2)
        if rc == 0:
            return False
        if rc != 2:                   # re-initialised before predicting: not a correction (as the reference)
            ref.health.corrections += 1
            ref.health.last_correct_tick = tick
        return True

    def take_reset_event(self) -> bool:
        """True once after each covariance reset (UKFEstimator.take_reset_event); clears the flag."""
        if not self._is_ukf:
            return False
        at = OFF["estimator.health.reset_event"]
        ev = self._mv[at] != 0.0
        self._mv[at] = 0.0
        return ev

    @property
    def ukf(self):
        return self._ref.ukf

    covariance_resets = counter("estimator.health.covariance_resets")
    input_rejects = counter("estimator.health.input_rejects", 3)

    @property
    def corrections(self) -> int:
        return self._ref.health.corrections

    def reset_filter(self) -> None:
        """After the cycle kernel re-initialised the mean (RC_UKF_RESET): filterpy's x and P as
        UKFEstimator._init_state sets them."""
        at = OFF["k.ukf_reset_mean"]
        self._ref.ukf.x = np.array(self._b[at:at + 10])
        self._ref.ukf.P = self._ref.P0.copy()
