"""The vehicle's actuators in the plant: elevator servo (position limit, rate limit, second-order lag)
and throttle limits, as plant states integrated inside the RK4 step.

Elevator servo (when `servo_wn_radps` is set), states dE [rad] (the applied deflection) and
dE_dot [rad/s], command u_c [rad] held over the step:

    u      = clamp(u_c, -L, +L)                              position limit (servo command limit)
    r_c    = clamp(wn / (2 zeta) (u - dE), -R, +R)           position loop -> rate demand, rate limit
    dE'    = dE_dot
    dE_dot'= 2 zeta wn (r_c - dE_dot)                        rate loop (valve / motor) lag

Unsaturated this is exactly dE'' = wn^2 (u - dE) - 2 zeta wn dE' (a second-order servo); dE_dot is a
first-order tracker of r_c, so |dE_dot| <= R holds exactly (the rate limit is a state bound, not an
algebraic clip of the output). The position limit L clamps the servo's command; the deflection can
pass it only by the servo's own overshoot (with the realistic figures 0.12 deg when it runs into the
limit at the full rate; tests/sim_bridge/plant/test_actuators.py).
Without a servo, a position limit alone clamps the held command (exact under zero-order hold); a rate
limit needs a servo (refused otherwise). Throttle limits clamp beta_c before the engine (11).

Presets (`[actuators] preset`):
  - `ideal` (default, the paper's): no limit, no rate limit, no lag - the command is the deflection.
  - `realistic`: +-30 deg, 60 deg/s, wn = 50 rad/s (8 Hz), zeta = 0.7, throttle in [0, 1].
    An all-moving elevon of a vehicle this size under Mach 15 hinge moments has an electromechanical or
    electro-hydraulic actuator of about 5-10 Hz small-signal bandwidth (50 rad/s sits 7x above the
    fastest loop of the DSC, the 6.6 rad/s pitch-rate loop, and costs it about 11 deg of phase);
    zeta = 0.7 is the usual servo-loop design point (4.6 % overshoot, no resonant peak); 60 deg/s is the
    rate of such an actuator at its hinge-moment load. Throttle (fuel equivalence ratio) at most 1
    (stoichiometric: richer adds almost no thrust in eq (14), 0.00336 per unit, and a scramjet combustor
    is limited by thermal choking), at least 0 (no negative fuel flow).
Units: the paper's inside (rad, rad/s); the scenario table is in degrees (named so).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

MAX_SERVO_LAG_S = 1.0       # 2 zeta / wn: the servo's low-frequency time lag [s]


@dataclass(frozen=True)
class ActuatorSpec:
    """Elevator and throttle actuators; None = no such limit / no lag."""

    elevator_limit_rad: float | None = None         # position limit +-L [rad]
    elevator_rate_limit_radps: float | None = None  # rate limit +-R [rad/s] (needs a servo)
    servo_wn_radps: float | None = None             # second-order servo natural frequency [rad/s]
    servo_zeta: float = 0.7                         # its damping [-]
    throttle_min: float | None = None               # beta_c limits [-]
    throttle_max: float | None = None

    @property
    def has_servo(self) -> bool:
        return self.servo_wn_radps is not None

    @property
    def is_ideal(self) -> bool:
        return self == ActuatorSpec()

    def servo_lag_s(self) -> float:
        """Low-frequency time lag 2 zeta / wn of the servo [s] (0 without one)."""
        return 2.0 * self.servo_zeta / self.servo_wn_radps if self.has_servo else 0.0


PRESETS: dict[str, ActuatorSpec] = {
    "ideal": ActuatorSpec(),
    "realistic": ActuatorSpec(elevator_limit_rad=math.radians(30.0), elevator_rate_limit_radps=math.radians(60.0),
                              servo_wn_radps=50.0, servo_zeta=0.7, throttle_min=0.0, throttle_max=1.0),
}

# [actuators] keys of a scenario -> (ActuatorSpec field, scale to the field's unit)
TABLE_KEYS = {"elevator_limit_deg": ("elevator_limit_rad", math.pi / 180.0),
              "elevator_rate_limit_degps": ("elevator_rate_limit_radps", math.pi / 180.0),
              "servo_wn_radps": ("servo_wn_radps", 1.0), "servo_zeta": ("servo_zeta", 1.0),
              "throttle_min": ("throttle_min", 1.0), "throttle_max": ("throttle_max", 1.0)}


def check_spec(a: ActuatorSpec, dt_s: float) -> None:
    """ValueError naming the `actuators.*` key of the first figure out of range."""
    def finite(v) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    L = a.elevator_limit_rad
    if L is not None and not (finite(L) and 0.0 < L <= math.pi / 2):
        raise ValueError(f"actuators.elevator_limit_deg must lie in (0, 90], got {math.degrees(L) if finite(L) else L!r}")
    R = a.elevator_rate_limit_radps
    if R is not None and not (finite(R) and R > 0.0 and R <= math.radians(10000.0)):
        raise ValueError(f"actuators.elevator_rate_limit_degps must lie in (0, 10000], got "
                         f"{math.degrees(R) if finite(R) else R!r}")
    if R is not None and not a.has_servo:
        raise ValueError("actuators.elevator_rate_limit_degps needs a servo: set actuators.servo_wn_radps")
    if not (finite(a.servo_zeta) and 0.1 <= a.servo_zeta <= 5.0):
        raise ValueError(f"actuators.servo_zeta must lie in [0.1, 5], got {a.servo_zeta!r}")
    wn = a.servo_wn_radps
    if wn is not None:
        if not (finite(wn) and wn > 0.0):
            raise ValueError(f"actuators.servo_wn_radps must be positive, got {wn!r}")
        if a.servo_lag_s() > MAX_SERVO_LAG_S:
            raise ValueError(f"actuators.servo_wn_radps: the servo's lag 2 zeta / wn = {a.servo_lag_s():.3g} s is "
                             f"above {MAX_SERVO_LAG_S:g} s")
        if wn * dt_s > 1.0:
            raise ValueError(f"actuators.servo_wn_radps = {wn:g} rad/s is too fast for the plant step "
                             f"{dt_s:g} s (wn * dt must be <= 1 for RK4; use plant_substeps)")
    lo, hi = a.throttle_min, a.throttle_max
    if lo is not None and not (finite(lo) and 0.0 <= lo <= 2.0):
        raise ValueError(f"actuators.throttle_min must lie in [0, 2], got {lo!r}")
    if hi is not None and not (finite(hi) and 0.0 < hi <= 2.5):
        raise ValueError(f"actuators.throttle_max must lie in (0, 2.5], got {hi!r}")
    if lo is not None and hi is not None and not lo < hi:
        raise ValueError(f"actuators.throttle_min ({lo}) must be below actuators.throttle_max ({hi})")


def actuator_spec(preset: str = "ideal", dt_s: float = 0.001, **table) -> ActuatorSpec:
    """The preset with the `[actuators]` table's keys (degrees where named so) applied and checked."""
    if preset not in PRESETS:
        raise ValueError(f"actuators.preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    changes = {}
    for key, value in table.items():
        if key not in TABLE_KEYS:
            raise ValueError(f"unknown key actuators.{key}; known: preset, {', '.join(TABLE_KEYS)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"actuators.{key} must be a finite number, got {value!r}")
        name, scale = TABLE_KEYS[key]
        changes[name] = float(value) * scale
    spec = replace(PRESETS[preset], **changes)
    check_spec(spec, dt_s)
    return spec


class Coeffs:
    """Servo constants folded once: L, R (inf when absent), wn / (2 zeta), 2 zeta wn."""

    __slots__ = ("L", "R", "k_pos", "k_rate")

    def __init__(self, a: ActuatorSpec) -> None:
        self.L = a.elevator_limit_rad if a.elevator_limit_rad is not None else math.inf
        self.R = a.elevator_rate_limit_radps if a.elevator_rate_limit_radps is not None else math.inf
        wn = a.servo_wn_radps or 0.0
        self.k_pos = wn / (2.0 * a.servo_zeta) if wn else 0.0
        self.k_rate = 2.0 * a.servo_zeta * wn


def servo_rhs(dE: float, dE_dot: float, u_c: float, s: Coeffs) -> tuple[float, float]:
    """(dE', dE_dot') of the elevator servo for the held command u_c [rad] (module docstring)."""
    L, R = s.L, s.R
    u = u_c if u_c <= L else L
    if u < -L:
        u = -L
    r = s.k_pos * (u - dE)
    if r > R:
        r = R
    elif r < -R:
        r = -R
    return dE_dot, s.k_rate * (r - dE_dot)
