"""The UKF's tuning derived from the flight computer's sensor datasheet (fcs.law.hardware), inside the law.

Every mode builds its estimator from the same FcsConfig, so every mode gets this tuning (in process,
lockstep, real time, a by-hand `fcs` process, compare-observers). From `cfg.datasheet`:
  - sigma_V, sigma_h, sigma_q, sigma_theta [unit per sample] = max(ukf.sigma_*, sqrt(noise^2 + LSB^2/12))
    (the ukf.sigma_* values are floors: the float32 wire of ideal sensors);
  - bias_theta_sigma [rad], bias_gyro_sigma [rad/s] = max(ukf value, |datasheet bias|) (the 1 sigma of
    the INS pitch and gyro bias states);
  - delay_h, delay_theta [s] = ukf.delay_* + the datasheet delays (compensated in the measurement model);
  - use_measured_q only with a noiseless gyro: a noisy gyro's q would reach the elevator through the
    DSC's a3 S3 term (1.4e-3 rad/s of gyro noise is 0.16 deg of elevator noise per sample, about
    230 deg/s RMS rate); the filter's q is then the output;
  - blend_time_s at least NOISY_BLEND_S: with noisy sensors each correction carries noise, and the
    start-up corrections move alpha^ by degrees (a 1.5 deg initial error); spread over 1 s instead of
    0.3 s they reach the DSC (which differentiates the estimate) as a slow drift, not as kicks
    (in the campaign: first-second elevator 8.7 -> 5.2 deg, RMS rate after 10 s 2.9 -> 2.2 deg/s).
The V and h biases have no state in the filter: a GPS-aided altitude bias of 5 ft becomes a 5 ft
altitude error, as it would on a real vehicle without another reference.
With the `ideal` datasheet the result is `cfg.ukf` itself (the paper configuration is unchanged).
"""
from __future__ import annotations

import dataclasses

from fcs.law.config import FcsConfig, UKFConfig

NOISY_BLEND_S = 1.0


def ukf_tuning(cfg: FcsConfig) -> UKFConfig:
    """cfg.ukf with the datasheet's figures applied (see the module docstring)."""
    u, ds = cfg.ukf, cfg.datasheet
    if ds.is_ideal:
        return u
    return dataclasses.replace(
        u,
        sigma_V_fps=max(u.sigma_V_fps, ds.V_fps.sample_sigma()),
        sigma_h_ft=max(u.sigma_h_ft, ds.h_ft.sample_sigma()),
        sigma_q_radps=max(u.sigma_q_radps, ds.q_radps.sample_sigma()),
        sigma_theta_rad=max(u.sigma_theta_rad, ds.theta_rad.sample_sigma()),
        bias_theta_sigma_rad=max(u.bias_theta_sigma_rad, abs(ds.theta_rad.bias)),
        bias_gyro_sigma_radps=max(u.bias_gyro_sigma_radps, abs(ds.q_radps.bias)),
        delay_h_s=u.delay_h_s + ds.h_ft.delay_s,
        delay_theta_s=u.delay_theta_s + ds.theta_rad.delay_s,
        use_measured_q=u.use_measured_q and ds.q_radps.noise_sigma == 0.0,
        blend_time_s=max(u.blend_time_s, NOISY_BLEND_S),
    )
