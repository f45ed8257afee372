"""Sliding mode observers of section VI: model form (78)-(81) and NN form (96)-(99).

Measured: V, h, q. Estimated: h^, q^, gamma^, alpha^. Both forms share the injections
eta1 h~ + k_h sat(h~/Phi_h) into h^ and eta2 q~ + k_q sat(q~/Phi_q) into q^ (h~ = h - h^,
q~ = q - q^). Resolutions of the printed equations (ERRATA E13, E15):
  - (81), (99): alpha^' = q - gamma^' + ...  (the print has q^ - gamma^, dimensionally wrong);
    the rate is the measured q by default, as the error dynamics (89) assume (ERRATA E14's poles
    -0.80 +- 0.52j); smo.alpha_rate_source = "q_hat" uses q^ as printed (slow poles -1.37, -0.23);
  - (98), (99) inject gamma~ and alpha~, which are not measured, with undefined Phi_gamma, Phi_alpha:
    the NN form uses the h~ and q~ injections of (78)-(81) (as (116) does).
The NN form replaces M^/I and the gamma dynamics by RBF networks f^_qc (97) and f^_gammac (98), with
update laws theta_qc' = Gamma_qc (q~ xi_qc - eta5 theta_qc) (after (111)) and
theta_gc' = Gamma_gc ((k_h / V) sat(h~/Phi_h) xi_gc - eta6 theta_gc) (after (121)).
All states are integrated by explicit Euler at the loop step (stable below about 1.5 ms, E14).
"""
from __future__ import annotations

import math

from fcs.law.config import SMOConfig
from fcs.law.control.rbf_bank import RBFBank
from fcs.law.estimation import onboard_model as om


def sat(x: float) -> float:
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


class _SMOBase:
    """Common state and injections; subclasses give the gamma and q model terms."""

    def __init__(self, cfg: SMOConfig) -> None:
        self.cfg = cfg
        self.h_hat = self.q_hat = self.gamma_hat = self.alpha_hat = 0.0
        self.h_err = self.q_err = 0.0
        self.q_dot = 0.0          # q^' of the last step [rad/s^2] (extrapolates a late q measurement)
        self.frozen = False
        self._rate_from_q_hat = cfg.alpha_rate_source == "q_hat"

    def reset(self, h_ft: float, q_radps: float, gamma_rad: float, alpha_rad: float) -> None:
        self.h_hat, self.q_hat, self.gamma_hat, self.alpha_hat = h_ft, q_radps, gamma_rad, alpha_rad

    def reseed(self, h_ft: float, q_radps: float) -> None:
        """Measured states back to the measurements; gamma^, alpha^ keep their estimates."""
        self.h_hat, self.q_hat = h_ft, q_radps

    def state(self) -> dict:
        d = {"h_hat": self.h_hat, "q_hat": self.q_hat, "gamma_hat": self.gamma_hat, "alpha_hat": self.alpha_hat}
        d.update({f"theta_{k}": n.theta.copy() for k, n in self.networks().items()})
        return d

    def set_state(self, d: dict) -> None:
        self.h_hat, self.q_hat = float(d["h_hat"]), float(d["q_hat"])
        self.gamma_hat, self.alpha_hat = float(d["gamma_hat"]), float(d["alpha_hat"])
        for k, n in self.networks().items():
            n.theta[:] = d[f"theta_{k}"]

    def _models(self, V, h, q, dE, beta_c) -> tuple[float, float]:
        raise NotImplementedError

    def _adapt(self, V: float, q_err: float, sh: float, dt: float) -> None:
        """Network update laws (NN form only); the model form has none."""

    def advance(self, V: float, h: float, q: float, dE: float, beta_c: float, dt: float,
                adapt: bool = True) -> None:
        """Propagate the estimates by dt with measurement (V, h, q) and the commands of this sample;
        adapt=False: no network update (the measurement is an extrapolated one, no new information)."""
        c = self.cfg
        h_err = h - self.h_hat
        q_err = q - self.q_hat
        sh = sat(h_err / c.phi_h_ft)
        sq = sat(q_err / c.phi_q_radps)
        g_model, q_model = self._models(V, h, q, dE, beta_c)
        h_dot = V * math.sin(self.gamma_hat) + c.eta1_ob * h_err + c.k_h * sh       # (78) / (96)
        q_dot = q_model + c.eta2_ob * q_err + c.k_q * sq                             # (79) / (97)
        g_dot = g_model + c.eta3_ob * h_err + c.k_gamma * sh                         # (80) / (98)
        rate = self.q_hat if self._rate_from_q_hat else q
        a_dot = rate - g_dot + c.eta4_ob * q_err + c.k_alpha * sq                    # (81) / (99)
        if adapt and not self.frozen:
            self._adapt(V, q_err, sh, dt)
        self.h_hat += dt * h_dot
        self.q_hat += dt * q_dot
        self.gamma_hat += dt * g_dot
        self.alpha_hat += dt * a_dot
        self.h_err, self.q_err = h_err, q_err
        self.q_dot = q_dot


class ModelSMO(_SMOBase):
    """Eqs (78)-(81): nominal-model L^, M^_yy and T (fcs.law.estimation.onboard_model)."""

    name = "smo-model"

    def _models(self, V, h, q, dE, beta_c):
        T = om.thrust_lbf(V, beta_c)
        return (om.gamma_dot_nominal(V, h, self.gamma_hat, self.alpha_hat, T),
                om.q_dot_nominal(V, self.alpha_hat, q, dE))

    def networks(self) -> dict:
        return {}


class NNSMO(_SMOBase):
    """Eqs (96)-(99) with h~/q~ injections (ERRATA E15) and RBF networks f^_qc, f^_gammac (one bank)."""

    name = "smo-nn"

    def __init__(self, cfg: SMOConfig, dt_s: float = 0.001) -> None:
        super().__init__(cfg)
        self.bank = RBFBank([cfg.qc, cfg.gammac], dt_s)
        self.qc, self.gammac = self.bank.nets
        self._dt_s = dt_s

    def _models(self, V, h, q, dE, beta_c):
        vn = V / self.cfg.V_norm_fps
        g, th = self.gamma_hat, self.gamma_hat + self.alpha_hat
        x = self.bank.x  # qc (gamma^, theta^, q, dE, V), gammac (gamma^, theta^, V)
        x[0] = g
        x[1] = th
        x[2] = q
        x[3] = dE
        x[4] = vn
        x[5] = g
        x[6] = th
        x[7] = vn
        self.bank.basis()
        out = self.bank.outputs()
        return float(out[1]), float(out[0])

    def _adapt(self, V: float, q_err: float, sh: float, dt: float) -> None:
        if dt != self._dt_s:
            raise ValueError(f"NNSMO was built for dt = {self._dt_s} s, stepped with {dt} s")
        s = self.bank.s
        s[0] = q_err                        # theta_qc' after (111)
        s[1] = self.cfg.k_h / V * sh        # theta_gammac' after (121)
        self.bank.adapt()

    def networks(self) -> dict:
        return {"qc": self.qc, "gammac": self.gammac}
