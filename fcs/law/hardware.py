"""What the flight computer knows of its hardware: the sensor datasheet and the actuator figures.

A real flight computer is configured from its sensors' and actuators' datasheets, not from the
simulator. These frozen dataclasses are part of `fcs.law.config.FcsConfig` (`datasheet`, `actuators`);
`[fcs.datasheet]` and `[fcs.actuators]` tables override them, and `preset = "..."` picks a preset
first. A scenario's plant-side `[sensors] preset` and `[actuators]` table are read by fcs.law.mission as
the default (the flight computer was built for the hardware it flies); an explicit [fcs.*] table may
disagree with the plant (a plant noisier than its datasheet is a test worth running).

Sensor channel figures (paper units of the channel): 1-sigma white noise per sample, the 1-sigma
(unknown) bias, the quantisation step (LSB, 0 = none) and the delay [s]. The `realistic` figures are
those of the plant's `realistic` sensor preset (sim_bridge/plant/sensors.py gives each its reason; a test
checks the two agree). Actuator figures: elevator position limit [rad], rate limit [rad/s], the
servo's natural frequency [rad/s] and damping, throttle limits [-]; inf = no such limit.
Nothing here imports the simulator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

INF = math.inf


@dataclass(frozen=True)
class ChannelSheet:
    """One sensor channel's datasheet figures, in the channel's unit (delay in s)."""

    noise_sigma: float = 0.0
    bias: float = 0.0
    quantum: float = 0.0
    delay_s: float = 0.0

    def sample_sigma(self) -> float:
        """1 sigma of one sample's error from noise and quantisation (LSB^2 / 12)."""
        return math.sqrt(self.noise_sigma ** 2 + self.quantum ** 2 / 12.0)


@dataclass(frozen=True)
class SensorDatasheet:
    """The six channels the vehicle can measure (which are present is the sensor suite's business)."""

    V_fps: ChannelSheet = ChannelSheet()
    h_ft: ChannelSheet = ChannelSheet()
    gamma_rad: ChannelSheet = ChannelSheet()
    alpha_rad: ChannelSheet = ChannelSheet()
    q_radps: ChannelSheet = ChannelSheet()
    theta_rad: ChannelSheet = ChannelSheet()

    @property
    def is_ideal(self) -> bool:
        return self == SensorDatasheet()


_DEG = math.pi / 180.0

DATASHEETS: dict[str, SensorDatasheet] = {
    "ideal": SensorDatasheet(),   # the paper's assumption: only the float32 wire
    "realistic": SensorDatasheet(
        V_fps=ChannelSheet(0.3, 1.0, 0.05, 0.020),             # flush air data blended with the INS
        h_ft=ChannelSheet(2.0, 5.0, 0.1, 0.020),               # GPS-aided inertial altitude
        gamma_rad=ChannelSheet(1.0e-5, 2.0e-5, 1.0e-6, 0.005),  # INS flight-path angle
        alpha_rad=ChannelSheet(0.1 * _DEG, 0.2 * _DEG, 1.0e-4, 0.020),  # flush air-data alpha
        q_radps=ChannelSheet(1.4e-3, 4.8e-5, 1.0e-4, 0.002),   # tactical-grade rate gyro
        theta_rad=ChannelSheet(0.01 * _DEG, 0.05 * _DEG, 1.0e-5, 0.005),  # GPS-aided INS pitch
    ),
}


@dataclass(frozen=True)
class ActuatorKnowledge:
    """The actuator figures the laws respect (inf: none). Radians inside, as the whole law."""

    elevator_limit_rad: float = INF
    elevator_rate_limit_radps: float = INF
    servo_wn_radps: float = INF       # second-order servo natural frequency (inf: no lag)
    servo_zeta: float = 0.7
    throttle_min: float = -INF
    throttle_max: float = INF

    @property
    def is_ideal(self) -> bool:
        return self == ActuatorKnowledge()


ACTUATORS: dict[str, ActuatorKnowledge] = {
    "ideal": ActuatorKnowledge(),
    "realistic": ActuatorKnowledge(elevator_limit_rad=30.0 * _DEG, elevator_rate_limit_radps=60.0 * _DEG,
                                   servo_wn_radps=50.0, servo_zeta=0.7, throttle_min=0.0, throttle_max=1.0),
}

# The plant-side [actuators] table's keys (degrees where named so) -> (ActuatorKnowledge field, scale).
PLANT_ACTUATOR_KEYS = {"elevator_limit_deg": ("elevator_limit_rad", _DEG),
                       "elevator_rate_limit_degps": ("elevator_rate_limit_radps", _DEG),
                       "servo_wn_radps": ("servo_wn_radps", 1.0), "servo_zeta": ("servo_zeta", 1.0),
                       "throttle_min": ("throttle_min", 1.0), "throttle_max": ("throttle_max", 1.0)}


def _finite_nonneg(key: str, v) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
        raise ValueError(f"{key} must be a finite number >= 0, got {v!r}")


def check_datasheet(ds: SensorDatasheet) -> None:
    """ValueError naming the `datasheet.<channel>.<figure>` key of the first bad figure."""
    for ch in ("V_fps", "h_ft", "gamma_rad", "alpha_rad", "q_radps", "theta_rad"):
        sheet = getattr(ds, ch)
        for fig in ("noise_sigma", "quantum", "delay_s"):
            _finite_nonneg(f"datasheet.{ch}.{fig}", getattr(sheet, fig))
        b = sheet.bias
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b):
            raise ValueError(f"datasheet.{ch}.bias must be a finite number, got {b!r}")
        if sheet.delay_s > 1.0:
            raise ValueError(f"datasheet.{ch}.delay_s must be at most 1 s, got {sheet.delay_s!r}")


def check_actuators(a: ActuatorKnowledge) -> None:
    """ValueError naming the `actuators.<figure>` key of the first figure out of range."""
    def num(key: str, v) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
            raise ValueError(f"actuators.{key} must be a number, got {v!r}")
        return float(v)

    L = num("elevator_limit_rad", a.elevator_limit_rad)
    if not (0.0 < L <= math.pi / 2 or L == INF):
        raise ValueError(f"actuators.elevator_limit_rad must lie in (0, pi/2] or be inf, got {L!r}")
    if not num("elevator_rate_limit_radps", a.elevator_rate_limit_radps) > 0.0:
        raise ValueError(f"actuators.elevator_rate_limit_radps must be positive, got {a.elevator_rate_limit_radps!r}")
    if not num("servo_wn_radps", a.servo_wn_radps) > 0.0:
        raise ValueError(f"actuators.servo_wn_radps must be positive (inf: no lag), got {a.servo_wn_radps!r}")
    zeta = num("servo_zeta", a.servo_zeta)
    if not 0.1 <= zeta <= 5.0:
        raise ValueError(f"actuators.servo_zeta must lie in [0.1, 5], got {zeta!r}")
    if 2.0 * zeta / a.servo_wn_radps > 1.0:
        raise ValueError(f"actuators.servo_wn_radps: the servo's lag 2 zeta / wn = {2.0 * zeta / a.servo_wn_radps:.3g} s "
                         "is above 1 s")
    lo, hi = num("throttle_min", a.throttle_min), num("throttle_max", a.throttle_max)
    if not lo < hi:
        raise ValueError(f"actuators.throttle_min ({lo}) must be below actuators.throttle_max ({hi})")
