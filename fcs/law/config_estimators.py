"""RBF networks (eq 27) and the estimators' gains: sliding mode observers (section VI, VII.b), the UKF.

Part of the flight computer's configuration (fcs.law.config.FcsConfig.smo, .ukf; re-exported by
fcs.law.config, which checks them); a file of its own to keep fcs/law/config.py readable.
"""
from __future__ import annotations

from dataclasses import dataclass

@dataclass(frozen=True)
class RBFConfig:
    """Gaussian RBF network of eq (27): centres on an even grid over [lo, hi]^dims, width sigma.

    gain is the diagonal of Gamma, leakage is the sigma-modification eta of the update law.
    """

    dims: int
    centres_per_dim: int
    lo: float
    hi: float
    sigma: float
    gain: float
    leakage: float


@dataclass(frozen=True)
class SMOConfig:
    """Sliding mode observer, eqs (78)-(81) and NN form (96)-(99), gains of sections VI, VII.b."""

    eta1_ob: float = 1.95     # [1/s]
    eta2_ob: float = 1.5      # [1/s]
    eta3_ob: float = 0.0001   # [rad/(ft s)]
    eta4_ob: float = 0.0082
    k_h: float = 1000.0       # [ft/s]
    k_q: float = 0.1          # [rad/s^2]
    k_gamma: float = 1.0      # [rad/s]
    k_alpha: float = 1.52     # [rad/s]
    phi_h_ft: float = 0.75    # boundary layer of sat(h~/Phi_h)
    phi_q_radps: float = 1.0  # boundary layer of sat(q~/Phi_q)
    V_norm_fps: float = 15160.0
    # Rate in (81)/(99): "q" (measured, as the error dynamics (89) assume; gives the poles of ERRATA E14,
    # -0.80 +- 0.52j) or "q_hat" (as printed in (81), (99) and (124); slow poles -1.37 and -0.23).
    alpha_rate_source: str = "q"
    # NN form (96)-(99): f_qc(gamma^, theta^, q, dE, V) and f_gammac(gamma^, theta^, V), section VII.b
    # qc: 2 centres per dimension (N = 32). The paper gives no count; with 3 (N = 243) the q^
    # adaptation loop has omega ~ sqrt(Gamma_qc |xi|^2) ~ 51 rad/s at damping ~0.016 and rings at 8 Hz.
    qc: RBFConfig = RBFConfig(5, 2, -0.2, 0.2, 2.0, 300.0, 0.001)    # Gamma_qc, eta_5
    gammac: RBFConfig = RBFConfig(3, 3, 0.0, 2.0, 2.0, 9000.0, 1e-5)  # Gamma_gammac, eta_6


@dataclass(frozen=True)
class UKFConfig:
    """Unscented Kalman filter estimator (fcs.law.estimation.ukf), paper units.

    State: V [ft/s], h [ft], gamma [rad], alpha [rad], q [rad/s] and five first-order Gauss-Markov
    parameters: k_aero, the relative error of rho S / m that scales lift, drag and thrust [-];
    b_gamma on gamma_dot [rad/s] (lift), b_q on q_dot [rad/s^2] (pitching moment), and the sensor
    biases b_theta on the INS pitch [rad] and b_gyro on the rate gyro [rad/s]. The mean is propagated
    at the loop rate (explicit Euler on the nominal model of fcs.law.estimation.onboard_model); the
    filterpy predict/update runs at `correct_rate_hz` on the measurement residuals averaged over the
    interval. 1 / (correct_rate_hz * dt_s) must be an integer.

    The filter's tuning is derived from the flight computer's sensor datasheet (FcsConfig.datasheet)
    by fcs.law.estimation.ukf_tuning, in every mode: the sigma_*, bias_theta/gyro sigmas below are floors
    (the datasheet's per-sample noise and biases raise them), delay_*_s are added to the datasheet's
    delays, and use_measured_q holds only for a gyro without datasheet noise.
    sigma_*: 1-sigma noise of one measurement sample (R is sigma^2 / samples averaged); the defaults
    are the float32 wire of the `ideal` sensors.
    delay_*_s: measurement delay compensated in h(x): h(t - d) = h - d V sin(gamma),
    theta(t - d) = theta - d q.
    proc_*_rts: process noise of each kinematic state as its 1-sigma random-walk growth [unit/sqrt(s)].
    k_aero_sigma, bias_*_sigma: steady-state 1 sigma of each parameter; *_tau_s: its correlation time [s].
    init_sigma_*: initial 1 sigma after a reset (V, h, q start at the measurement, gamma at 0,
    alpha at trim.alpha_rad or theta - gamma when theta is measured; the parameters at 0 with their
    steady-state sigma).
    With V, h, q only, alpha and the lift scale are separable only through thrust changes and
    manoeuvres; in steady flight alpha rests on the lift model within the k_aero / b_gamma priors.
    ut_*: Merwe scaled sigma points (alpha, beta, kappa). engine_*: the nominal engine of eq (11),
    driven by the throttle command, gives the thrust of the process model (ERRATA E2).
    blend_time_s: each correction reaches the output linearly over this time (0: at once), so gamma^
    and alpha^ have no steps (the DSC differentiates them twice through its 5 ms filters); the filter's
    own mean jumps as usual. use_measured_q: output the gyro's q (as the SMOs do), not the filtered one.
    """

    correct_rate_hz: float = 50.0
    blend_time_s: float = 0.3
    use_measured_q: bool = True
    sigma_V_fps: float = 0.01
    sigma_h_ft: float = 0.01
    sigma_q_radps: float = 1.0e-5
    sigma_theta_rad: float = 1.0e-5
    delay_h_s: float = 0.0
    delay_theta_s: float = 0.0
    proc_V_fps_rts: float = 0.05
    proc_h_ft_rts: float = 0.01
    proc_gamma_rad_rts: float = 3.0e-5
    proc_alpha_rad_rts: float = 1.0e-5
    proc_q_radps_rts: float = 1.0e-4
    k_aero_sigma: float = 0.15
    k_aero_tau_s: float = 600.0
    bias_gamma_sigma_radps: float = 3.0e-4
    bias_gamma_tau_s: float = 20.0
    bias_q_sigma_radps2: float = 0.5
    bias_q_tau_s: float = 5.0
    bias_theta_sigma_rad: float = 1.0e-5
    bias_theta_tau_s: float = 600.0
    bias_gyro_sigma_radps: float = 1.0e-6
    bias_gyro_tau_s: float = 600.0
    init_sigma_V_fps: float = 1.0
    init_sigma_h_ft: float = 1.0
    init_sigma_gamma_rad: float = 0.01
    init_sigma_alpha_rad: float = 0.035
    init_sigma_q_radps: float = 1.0e-3
    ut_alpha: float = 1.0
    ut_beta: float = 2.0
    ut_kappa: float = 0.0
    engine_xi: float = 0.7
    engine_wn_radps: float = 20.0
