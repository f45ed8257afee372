"""The UKF estimator's records: its health counters, its noise constants, the last good measurement,
and the inputs of one predict (fcs.law.estimation.ukf.UKFEstimator). Plain slots, no behaviour."""
from __future__ import annotations


class UKFHealth:
    """What the estimator counts: rejected samples by fcs.law.input_check reason, covariance resets
    (and the event flag telemetry reads once), corrections and the tick of the last, missed samples
    caught up by propagation, sample steps going backwards or jumping too far."""

    __slots__ = ("input_rejects", "covariance_resets", "reset_event", "corrections", "last_correct_tick",
                 "skipped_steps", "step_discontinuities")

    def __init__(self) -> None:
        self.input_rejects = [0, 0, 0]
        self.covariance_resets = 0
        self.reset_event = False
        self.corrections = 0
        self.last_correct_tick = -1
        self.skipped_steps = 0
        self.step_discontinuities = 0


class UKFNoise:
    """The tuning's noise constants: the parameters' time constants tau [s] (k_a, b_gamma, b_q,
    b_theta, b_gyro) and 1/tau, their variances, the kinematic states' process variance rates
    [unit^2/s], the measurement variances (V, h, q, theta) and the h and theta delays [s]."""

    __slots__ = ("tau", "inv_tau", "bias_var", "proc_var", "R_var", "delay_h", "delay_theta")

    def __init__(self, u) -> None:
        self.tau = (u.k_aero_tau_s, u.bias_gamma_tau_s, u.bias_q_tau_s, u.bias_theta_tau_s, u.bias_gyro_tau_s)
        self.inv_tau = tuple(1.0 / tau for tau in self.tau)
        self.bias_var = (u.k_aero_sigma ** 2, u.bias_gamma_sigma_radps ** 2, u.bias_q_sigma_radps2 ** 2,
                         u.bias_theta_sigma_rad ** 2, u.bias_gyro_sigma_radps ** 2)
        self.proc_var = (u.proc_V_fps_rts ** 2, u.proc_h_ft_rts ** 2, u.proc_gamma_rad_rts ** 2,
                         u.proc_alpha_rad_rts ** 2, u.proc_q_radps_rts ** 2)
        self.R_var = (u.sigma_V_fps ** 2, u.sigma_h_ft ** 2, u.sigma_q_radps ** 2, u.sigma_theta_rad ** 2)
        self.delay_h, self.delay_theta = u.delay_h_s, u.delay_theta_s


class LastGood:
    """The last accepted measurement: values V [ft/s], h [ft], q [rad/s], theta [rad] (0 without
    the INS pitch), whether it had theta, and whether there has been one."""

    __slots__ = ("values", "theta", "have")

    def __init__(self) -> None:
        self.values = [0.0, 0.0, 0.0, 0.0]
        self.theta = False
        self.have = False


class PredictInputs:
    """What fx uses during one filterpy predict: the centre F(x_post), the fine 1 kHz mean, and the
    interval's mean elevator [rad] and engine throttle state."""

    __slots__ = ("centre", "fine", "dE", "beta")

    def __init__(self) -> None:
        self.centre: list | None = None
        self.fine: list | None = None
        self.dE = self.beta = 0.0
