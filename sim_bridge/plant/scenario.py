"""The plant's part of a scenario file: what the vehicle stand-in reads, and nothing of the flight law.

A scenario TOML holds both sides (see sim_bridge/scenarios/). The plant reads the header (name,
duration_s, dt_s: fcs.law.values.scenario_header, the same rules as the flight computer), `[plant]`
(preset and/or Table 1 deltas; `kernels`: "compiled" (default) or "reference", the plant's arithmetic), `[initial]` (offsets from the nominal trim), `[sensors]` (suite,
preset, seed), `[actuators]` (preset ideal | realistic and figures, sim_bridge.plant.actuators) and
`plant_substeps`; the flight computer's tables (`[commands]`, `[fcs]`) are its
business (fcs.law.mission), except that the default sensor suite follows `fcs.estimator` (full state
for `truth`, air data otherwise), read here as a plain string. Every key is checked before anything
runs; errors name the key. sim_bridge.tools.scenario joins this with the mission.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from fcs.law.values import ScenarioError, choice, integer, number, read_toml, scenario_header, table
from sim_bridge.plant.actuators import ActuatorSpec, actuator_spec
from sim_bridge.plant.params import PARAM_NAMES, PlantParams, plant_params
from sim_bridge.plant.plant_sim import SUITES
from sim_bridge.plant.sensors import PRESET_NAMES as SENSOR_PRESETS
from sim_bridge.plant.trim import H_TRIM_FT, V_TRIM_FPS, trim

PLANT_KEYS = frozenset({"name", "description", "duration_s", "dt_s", "plant", "initial", "sensors",
                        "actuators", "plant_substeps"})
# Offsets from the nominal trim: key -> (state index, bound). The bounds keep the start inside the
# model's envelope (sim_bridge.plant.plant_sim.DIVERGENCE_LIMITS).
KERNELS = ("compiled", "reference")   # [plant] kernels
MAX_PARAM = 1.0e6   # any [plant] number (Table 1 deltas are within (-1, 1) besides)
OFFSET_KEYS = {"V_fps": (0, 3000.0), "h_ft": (1, 20000.0), "gamma_deg": (2, 30.0), "alpha_deg": (3, 30.0),
               "q_degps": (4, 100.0)}


@dataclass(frozen=True)
class PlantScenario:
    """The vehicle's side of a scenario (paper units; offsets in the key's unit)."""

    name: str
    description: str = ""
    duration_s: float = 60.0
    dt_s: float = 0.001
    plant_substeps: int = 1
    plant: PlantParams = field(default_factory=PlantParams)
    plant_preset: str = "nominal"
    initial_offsets: dict = field(default_factory=dict)
    sensor_suite: str = "full"
    sensor_preset: str = "ideal"
    sensor_seed: int = 1
    actuators: ActuatorSpec = field(default_factory=ActuatorSpec)
    actuator_preset: str = "ideal"
    plant_kernels: str = "compiled"       # [plant] kernels: compiled (sim_bridge.plant.kernels) | reference

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s / self.dt_s))

    def initial_inputs(self) -> np.ndarray:
        """Actuators at the start: the nominal trim throttle and elevator (beta_c, deltaE)."""
        return trim(PlantParams(), V_TRIM_FPS, H_TRIM_FT).inputs()

    def initial_state(self) -> np.ndarray:
        """Nominal trim (V = 15060 ft/s, h = 110000 ft) plus the scenario's offsets."""
        x0 = trim(PlantParams(), V_TRIM_FPS, H_TRIM_FT).state()
        for key, value in self.initial_offsets.items():
            idx = OFFSET_KEYS[key][0]
            x0[idx] += math.radians(value) if key.endswith(("_deg", "_degps")) else value
        return x0


def _actuators(d: dict, dt_s: float) -> tuple[str, ActuatorSpec]:
    """The plant's [actuators] table: a preset and figures, checked (errors name the key)."""
    act_t = d.get("actuators", {})
    if not isinstance(act_t, dict):
        raise ScenarioError("[actuators] must be a table")
    act_t = dict(act_t)
    preset = act_t.pop("preset", "ideal")
    if not isinstance(preset, str):
        raise ScenarioError(f"actuators.preset must be a string, got {preset!r}")
    try:
        return preset, actuator_spec(preset, dt_s, **act_t)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from exc


def plant_scenario_from_dict(d: dict) -> PlantScenario:
    """The plant's part of a scenario dict (the flight computer's tables are not read, nor refused)."""
    name, duration, dt = scenario_header(d)
    substeps = integer("plant_substeps", d.get("plant_substeps", 1), 1, 100)
    act_preset, actuators = _actuators(d, dt / substeps)
    plant_t = table(d, "plant", {"preset", "kernels", *PARAM_NAMES})
    preset = plant_t.get("preset", "nominal")
    kernels = choice("plant.kernels", plant_t.get("kernels", "compiled"), KERNELS)
    overrides = {k: v for k, v in plant_t.items() if k not in ("preset", "kernels")}
    for k, v in overrides.items():
        if not isinstance(v, bool):
            number(f"plant.{k}", v, -MAX_PARAM, MAX_PARAM)
    try:
        plant = plant_params(preset, **overrides)
    except ValueError as exc:
        raise ScenarioError(f"plant: {exc}") from exc
    init_t = table(d, "initial", set(OFFSET_KEYS))
    offsets = {k: number(f"initial.{k}", v, -OFFSET_KEYS[k][1], OFFSET_KEYS[k][1]) for k, v in init_t.items()}
    sens_t = table(d, "sensors", {"suite", "preset", "seed"})
    fcs_t = d.get("fcs", {})
    estimator = fcs_t.get("estimator", "truth") if isinstance(fcs_t, dict) else "truth"
    suite = choice("sensors.suite", sens_t.get("suite", "full" if estimator == "truth" else "air-data"),
                   tuple(SUITES))
    sens_preset = choice("sensors.preset", sens_t.get("preset", "ideal"), SENSOR_PRESETS)
    seed = integer("sensors.seed", sens_t.get("seed", 1), 0, 2**63 - 1)
    desc = d.get("description", "")
    if not isinstance(desc, str):
        raise ScenarioError("description must be a string")
    return PlantScenario(name=name, description=desc, duration_s=duration, dt_s=dt, plant_substeps=substeps,
                         plant=plant, plant_preset=preset, initial_offsets=offsets, sensor_suite=suite,
                         sensor_preset=sens_preset, sensor_seed=seed, actuators=actuators,
                         actuator_preset=act_preset, plant_kernels=kernels)


def builtin_names() -> list[str]:
    """The built-in scenarios (sim_bridge/scenarios/*.toml), by name."""
    folder = resources.files("sim_bridge") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def scenario_path(name_or_path: str) -> Path:
    """The TOML file of a built-in scenario name (fig2..fig7, ...) or of a path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"scenario file {name_or_path} does not exist")
        return path
    names = builtin_names()
    if name_or_path not in names:
        raise ScenarioError(f"unknown scenario {name_or_path!r}; built-in: {', '.join(names)}")
    return Path(str(resources.files("sim_bridge") / "scenarios" / f"{name_or_path}.toml"))


def load_plant_scenario(name_or_path: str, duration_s: float | None = None) -> PlantScenario:
    """The plant's part of a built-in scenario or a scenario file (optionally with another duration)."""
    d = read_toml(scenario_path(name_or_path))
    if duration_s is not None:
        d["duration_s"] = duration_s
    return plant_scenario_from_dict(d)
