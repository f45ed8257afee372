"""The flight computer's gains as read-only MAVLink parameters of the ground-station port.

Source: the scenario's [fcs] configuration (fcs.config.FcsConfig), which the plant reads from the
same scenario file the flight computer is started with (`hsv run` gives both processes the one
resolved scenario.toml). The values are therefore what the flight computer was configured with;
started by hand with different files, the plant shows its own copy. Nothing here can change a gain:
the table is built once, as a tuple, and PARAM_SET is refused (gcs_port.py).

Every value is sent as MAV_PARAM_TYPE_REAL32 (float32, as the MAVLink parameter protocol carries
it); FCS_ESTIMATOR is the index in fcs.config.ESTIMATORS. Names are at most 16 characters.
The README's parameter table lists exactly PARAMS (checked by tests/test_gcs_port.py).
"""
from __future__ import annotations

from fcs.config import ESTIMATORS, FcsConfig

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


def _value(cfg: FcsConfig, path: str) -> float:
    obj = cfg
    for part in path.split("."):
        obj = getattr(obj, part)
    if path == "estimator":
        return float(ESTIMATORS.index(obj))
    return float(obj)


class ParamTable:
    """Immutable (name, value) table with lookups by index and by name."""

    def __init__(self, cfg: FcsConfig) -> None:
        self.names: tuple[str, ...] = tuple(p[0] for p in PARAMS)
        self.values: tuple[float, ...] = tuple(_value(cfg, p[1]) for p in PARAMS)
        self.ids: tuple[bytes, ...] = tuple(n.encode("ascii") for n in self.names)
        self._index = {n: i for i, n in enumerate(self.names)}

    def __len__(self) -> int:
        return len(self.names)

    def index_of(self, name: str) -> int:
        """Index of a parameter name (case-insensitive, as MAVProxy upper-cases), or -1."""
        return self._index.get(name.upper(), -1)
