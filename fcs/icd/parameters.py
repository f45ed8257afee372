"""The flight computer's read-only parameters: MAVLink param ids (at most 16 characters), the
configuration field each one reads (fcs.law.config.FcsConfig, dotted), unit and meaning.

The flight computer sends their values to the plant on the HIL link as PARAM_VALUE (REAL32), once when
the link is up and then one a second in turn (fcs.app.parameters); the plant's ground-station port
forwards them (sim_bridge.app.gcs_params). FCS_ESTIMATOR is the index in fcs.law.config.ESTIMATORS.
The parameter table of docs/ground-station.md lists exactly PARAMS (checked by the tests).
"""
from __future__ import annotations

# (name, dotted path in FcsConfig, unit, meaning)
PARAMS: tuple[tuple[str, str, str, str], ...] = (
    ("FCS_DT", "dt_s", "s", "control period"),
    ("FCS_ESTIMATOR", "estimator", "-", "0 truth, 1 smo-model, 2 smo-nn, 3 ukf"),
    ("FCS_XFER_T", "transfer_time_s", "s", "bumpless-transfer fade time"),
    ("ALT_FLT_K", "altitude_filter.gain", "-", "altitude command filter gain k of k/(s+a)^3"),
    ("ALT_FLT_POLE", "altitude_filter.pole_radps", "rad/s", "altitude command filter pole a"),
    ("SPD_FLT_K", "speed_filter.gain", "-", "speed command filter gain"),
    ("SPD_FLT_POLE", "speed_filter.pole_radps", "rad/s", "speed command filter pole"),
    ("GUID_K_HF", "guidance.k_hf_per_s", "1/s", "eq (24) altitude-error gain"),
    ("PI_KP", "pi.kp_per_fps", "1/(ft/s)", "PI airspeed proportional gain"),
    ("PI_KI", "pi.ki_per_fps_s", "1/(ft/s s)", "PI airspeed integral gain"),
    ("PI_THR_MIN", "pi.throttle_min", "-", "throttle clamp, low"),
    ("PI_THR_MAX", "pi.throttle_max", "-", "throttle clamp, high"),
    ("DSC_ALPHA1", "dsc.alpha1", "1/s", "DSC surface gain, eq (35)"),
    ("DSC_ALPHA2", "dsc.alpha2", "1/s", "DSC surface gain, eq (41)"),
    ("DSC_ALPHA3", "dsc.alpha3", "1/s", "DSC surface gain, eq (48)"),
    ("DSC_TAU2", "dsc.tau2_s", "s", "DSC filter time constant, eq (53)"),
    ("DSC_TAU3", "dsc.tau3_s", "s", "DSC filter time constant"),
    ("DSC_V_NORM", "dsc.V_norm_fps", "ft/s", "network input normalisation of V"),
    ("DSC_GF1_GAIN", "dsc.gf1.gain", "-", "RBF gf1 adaptation gain Gamma"),
    ("DSC_GF1_ETA", "dsc.gf1.leakage", "-", "RBF gf1 sigma-modification eta"),
    ("DSC_G1_GAIN", "dsc.g1.gain", "-", "RBF g1 adaptation gain"),
    ("DSC_G1_ETA", "dsc.g1.leakage", "-", "RBF g1 leakage"),
    ("DSC_GF3_GAIN", "dsc.gf3.gain", "-", "RBF gf3 adaptation gain"),
    ("DSC_GF3_ETA", "dsc.gf3.leakage", "-", "RBF gf3 leakage"),
    ("DSC_G3_GAIN", "dsc.g3.gain", "-", "RBF g3 adaptation gain"),
    ("DSC_G3_ETA", "dsc.g3.leakage", "-", "RBF g3 leakage"),
    ("SMO_ETA1", "smo.eta1_ob", "1/s", "observer gain eta1"),
    ("SMO_ETA2", "smo.eta2_ob", "1/s", "observer gain eta2"),
    ("SMO_ETA3", "smo.eta3_ob", "rad/(ft s)", "observer gain eta3"),
    ("SMO_ETA4", "smo.eta4_ob", "-", "observer gain eta4"),
    ("SMO_K_H", "smo.k_h", "ft/s", "sliding gain on h~"),
    ("SMO_K_Q", "smo.k_q", "rad/s^2", "sliding gain on q~"),
    ("SMO_K_GAMMA", "smo.k_gamma", "rad/s", "sliding gain, gamma channel"),
    ("SMO_K_ALPHA", "smo.k_alpha", "rad/s", "sliding gain, alpha channel"),
    ("SMO_PHI_H", "smo.phi_h_ft", "ft", "boundary layer of sat(h~/Phi_h)"),
    ("SMO_PHI_Q", "smo.phi_q_radps", "rad/s", "boundary layer of sat(q~/Phi_q)"),
    ("SMO_QC_GAIN", "smo.qc.gain", "-", "NN-form observer qc network gain"),
    ("SMO_QC_ETA", "smo.qc.leakage", "-", "qc network leakage"),
    ("SMO_GC_GAIN", "smo.gammac.gain", "-", "NN-form observer gammac network gain"),
    ("SMO_GC_ETA", "smo.gammac.leakage", "-", "gammac network leakage"),
    ("UKF_RATE", "ukf.correct_rate_hz", "Hz", "UKF correction rate"),
    ("UKF_BLEND_T", "ukf.blend_time_s", "s", "UKF correction blend time"),
    ("TRIM_ALPHA", "trim.alpha_rad", "rad", "nominal trim angle of attack"),
    ("TRIM_ELEV", "trim.elevator_rad", "rad", "nominal trim elevator"),
    ("TRIM_THR", "trim.throttle", "-", "nominal trim throttle"),
)
NAMES: tuple[str, ...] = tuple(p[0] for p in PARAMS)
