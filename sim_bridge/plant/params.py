"""Vehicle constants and the seven uncertain parameters of Table 1 (section III), paper units.

A `PlantParams` is frozen: a run's plant never changes under it. Presets:
  - `nominal`: every delta zero;
  - `paper-corner`: the section VII.a case, dm, dI, dCMa at -2x their Table 1 bounds and
    dS, dc, drho, dce at +2x.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

MU_FT3_S2 = 1.39e16        # gravitational constant mu [ft^3/s^2]
R_EARTH_FT = 20_903_500.0  # radius of the Earth R_E [ft]

M0_SLUG = 9375.0           # nominal mass m_0 [slug]
I0_SLUGFT2 = 7.0e6         # nominal pitch inertia I_0 [slug ft^2]
S0_FT2 = 3603.0            # nominal reference area S_0 [ft^2]
CBAR0_FT = 80.0            # nominal reference length c_0 [ft]
RHO0_SLUGFT3 = 0.24325e-4  # nominal air density rho_0 at 110,000 ft [slug/ft^3] (constant, as printed)
CE0 = 0.0292               # nominal elevator coefficient c_e, eq (23)

# Table 1: maximum additive uncertainty |delta| of each parameter.
TABLE1_BOUNDS = {
    "dm": 0.03, "dI": 0.02, "dS": 0.01, "dc": 0.01, "drho": 0.06, "dce": 0.03, "dCMa": 0.1,
}


@dataclass(frozen=True)
class PlantParams:
    """Additive uncertainties of eqs (15), (18)-(23), plus engine and actuator options.

    Engine eq (11): damping engine_xi, natural frequency engine_wn_radps (not given in the paper,
    ERRATA E2). Actuator position limits are off by default, as in the paper.
    """

    dm: float = 0.0
    dI: float = 0.0
    dS: float = 0.0
    dc: float = 0.0
    drho: float = 0.0
    dce: float = 0.0
    dCMa: float = 0.0
    engine_xi: float = 0.7
    engine_wn_radps: float = 20.0
    ct_slope: float = 0.02576          # C_T slope of eq (14) for beta < 1 (ERRATA E1: 0.022576 is a typo)
    limit_actuators: bool = False
    elevator_limit_rad: float = 0.5236  # +-30 deg, used only when limit_actuators
    throttle_min: float = 0.0           # used only when limit_actuators
    throttle_max: float = 2.0

    # duplicates: accepted (docs/duplicates.md): one property per dispersed parameter, eqs (18)-(23)
    @property
    def m_slug(self) -> float:
        return M0_SLUG * (1.0 + self.dm)          # eq (18)

    @property
    def Iyy_slugft2(self) -> float:
        return I0_SLUGFT2 * (1.0 + self.dI)       # eq (19)

    @property
    def S_ft2(self) -> float:
        return S0_FT2 * (1.0 + self.dS)           # eq (20)

    @property
    def cbar_ft(self) -> float:
        return CBAR0_FT * (1.0 + self.dc)         # eq (21)

    @property
    def rho_slugft3(self) -> float:
        return RHO0_SLUGFT3 * (1.0 + self.drho)   # eq (22)

    @property
    def ce(self) -> float:
        return CE0 * (1.0 + self.dce)             # eq (23)

    def deltas(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in TABLE1_BOUNDS}


PRESETS: dict[str, PlantParams] = {
    "nominal": PlantParams(),
    "paper-corner": PlantParams(
        dm=-2 * TABLE1_BOUNDS["dm"], dI=-2 * TABLE1_BOUNDS["dI"], dCMa=-2 * TABLE1_BOUNDS["dCMa"],
        dS=2 * TABLE1_BOUNDS["dS"], dc=2 * TABLE1_BOUNDS["dc"], drho=2 * TABLE1_BOUNDS["drho"],
        dce=2 * TABLE1_BOUNDS["dce"],
    ),
}

PARAM_NAMES = tuple(f.name for f in fields(PlantParams))


def plant_params(preset: str = "nominal", **overrides) -> PlantParams:
    """A preset with individual fields overridden; unknown preset or field names are refused."""
    if preset not in PRESETS:
        raise ValueError(f"unknown plant preset {preset!r}; known: {', '.join(PRESETS)}")
    bad = [k for k in overrides if k not in PARAM_NAMES]
    if bad:
        raise ValueError(f"unknown plant parameter(s) {', '.join(bad)}; known: {', '.join(PARAM_NAMES)}")
    p = replace(PRESETS[preset], **overrides)
    if p.engine_wn_radps <= 0 or p.engine_xi <= 0:
        raise ValueError("plant.engine_wn_radps and plant.engine_xi must be positive")
    for k in TABLE1_BOUNDS:
        if not -1.0 < getattr(p, k) < 1.0:
            raise ValueError(f"plant.{k} = {getattr(p, k)} is outside (-1, 1): the parameter would vanish")
    return p
