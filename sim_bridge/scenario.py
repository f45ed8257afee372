"""Scenarios: small TOML files that say what to fly (section VII and users' own).

A scenario gives the plant (preset and/or individual Table 1 deltas), the initial-state offsets
from the nominal trim, the raw command steps, the estimator, the sensor suite, the actuators
(`[actuators]`: preset ideal | realistic and figures, sim_bridge.actuators), the duration and
the time step, and optional flight-computer gain overrides ([fcs] tables, same keys as
fcs.config.FcsConfig). The six paper scenarios ship in sim_bridge/scenarios/. Every key is checked
before anything runs; errors name the key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from fcs.config import FcsConfig
from fcs.control.commands import CommandSchedule
from fcs.mission import MissionError, mission_from_dict, number, read_toml, table
from sim_bridge.actuators import ActuatorSpec, actuator_spec
from sim_bridge.params import PARAM_NAMES, PlantParams, plant_params
from sim_bridge.plant_sim import SUITES
from sim_bridge.trim import H_TRIM_FT, V_TRIM_FPS, trim


ScenarioError = MissionError  # one error type for both sides of a scenario file

OFFSET_KEYS = {"V_fps": 0, "h_ft": 1, "gamma_deg": 2, "alpha_deg": 3, "q_degps": 4}
SENSOR_PRESETS = ("ideal", "realistic")


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str = ""
    duration_s: float = 60.0
    dt_s: float = 0.001
    plant_substeps: int = 1
    plant: PlantParams = field(default_factory=PlantParams)
    plant_preset: str = "nominal"
    initial_offsets: dict = field(default_factory=dict)  # OFFSET_KEYS -> value
    schedule: CommandSchedule = field(default_factory=CommandSchedule)
    fcs: FcsConfig = field(default_factory=FcsConfig)
    sensor_suite: str = "full"
    sensor_preset: str = "ideal"
    sensor_seed: int = 1
    actuators: ActuatorSpec = field(default_factory=ActuatorSpec)
    actuator_preset: str = "ideal"
    source: str = ""  # the TOML file it was read from

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s / self.dt_s))

    @property
    def uses_observer(self) -> bool:
        return self.fcs.estimator != "truth"

    def initial_inputs(self) -> np.ndarray:
        """Actuators at the start: the nominal trim throttle and elevator (beta_c, deltaE)."""
        return trim(PlantParams(), V_TRIM_FPS, H_TRIM_FT).inputs()

    def initial_state(self) -> np.ndarray:
        """Nominal trim (V = 15060 ft/s, h = 110000 ft) plus the scenario's offsets."""
        x0 = trim(PlantParams(), V_TRIM_FPS, H_TRIM_FT).state()
        for key, value in self.initial_offsets.items():
            idx = OFFSET_KEYS[key]
            x0[idx] += math.radians(value) if key.endswith(("_deg", "_degps")) else value
        return x0


def _actuators(d: dict) -> tuple[str, ActuatorSpec]:
    """The plant's [actuators] table (checked first: the flight computer reads it as a hint too)."""
    act_t = d.get("actuators", {})
    if not isinstance(act_t, dict):
        raise ScenarioError("[actuators] must be a table")
    act_t = dict(act_t)
    preset = act_t.pop("preset", "ideal")
    if not isinstance(preset, str):
        raise ScenarioError(f"actuators.preset must be a string, got {preset!r}")
    dt, substeps = d.get("dt_s", 0.001), d.get("plant_substeps", 1)
    dt = dt if isinstance(dt, (int, float)) and not isinstance(dt, bool) and dt > 0 else 0.001
    substeps = substeps if isinstance(substeps, int) and not isinstance(substeps, bool) and substeps >= 1 else 1
    try:
        return preset, actuator_spec(preset, dt / substeps, **act_t)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from exc


def scenario_from_dict(d: dict, source: str = "") -> Scenario:
    """Both sides of a scenario: the flight computer's mission (fcs.mission) and the plant's part."""
    act_preset, actuators = _actuators(d)
    mission = mission_from_dict(d)
    substeps = d.get("plant_substeps", 1)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or not 1 <= substeps <= 100:
        raise ScenarioError(f"plant_substeps must be an integer in 1..100, got {substeps!r}")
    plant_t = table(d, "plant", {"preset", *PARAM_NAMES})
    preset = plant_t.get("preset", "nominal")
    overrides = {k: v for k, v in plant_t.items() if k != "preset"}
    for k, v in overrides.items():
        if not isinstance(v, bool):
            number(f"plant.{k}", v)
    try:
        plant = plant_params(preset, **overrides)
    except ValueError as exc:
        raise ScenarioError(f"plant: {exc}") from exc
    init_t = table(d, "initial", set(OFFSET_KEYS))
    offsets = {k: number(f"initial.{k}", v) for k, v in init_t.items()}
    sens_t = table(d, "sensors", {"suite", "preset", "seed"})
    estimator = mission.fcs.estimator
    suite = sens_t.get("suite", "full" if estimator == "truth" else "air-data")
    if suite not in SUITES:
        raise ScenarioError(f"sensors.suite must be one of {', '.join(SUITES)}, got {suite!r}")
    if estimator == "truth" and suite != "full":
        raise ScenarioError("sensors.suite must be 'full' for estimator 'truth' (gamma and alpha measured)")
    sens_preset = sens_t.get("preset", "ideal")
    if sens_preset not in SENSOR_PRESETS:
        raise ScenarioError(f"sensors.preset must be one of {', '.join(SENSOR_PRESETS)}, got {sens_preset!r}")
    seed = sens_t.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"sensors.seed must be a non-negative integer, got {seed!r}")
    desc = d.get("description", "")
    if not isinstance(desc, str):
        raise ScenarioError("description must be a string")
    return Scenario(name=mission.name, description=desc, duration_s=mission.duration_s, dt_s=mission.dt_s,
                    plant_substeps=substeps, plant=plant, plant_preset=preset, initial_offsets=offsets,
                    schedule=mission.schedule, fcs=mission.fcs, sensor_suite=suite,
                    sensor_preset=sens_preset, sensor_seed=seed, actuators=actuators,
                    actuator_preset=act_preset, source=source)


def builtin_names() -> list[str]:
    folder = resources.files("sim_bridge") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def scenario_path(name_or_path: str) -> Path:
    """The TOML file of a built-in scenario name (fig2..fig7) or of a path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"scenario file {name_or_path} does not exist")
        return path
    names = builtin_names()
    if name_or_path not in names:
        raise ScenarioError(f"unknown scenario {name_or_path!r}; built-in: {', '.join(names)}")
    return Path(str(resources.files("sim_bridge") / "scenarios" / f"{name_or_path}.toml"))


def scenario_data(name_or_path: str, **overrides) -> tuple[Path, dict]:
    """(file, its TOML tables with the top-level `overrides` applied), unchecked."""
    path = scenario_path(name_or_path)
    data = read_toml(path)
    data.update({k: v for k, v in overrides.items() if v is not None})
    return path, data


def load_scenario(name_or_path: str, **overrides) -> Scenario:
    """A built-in scenario by name or a TOML file by path; top-level `overrides` (e.g.
    duration_s=10, fcs={...}) replace the file's values before checking."""
    path, data = scenario_data(name_or_path, **overrides)
    return scenario_from_dict(data, str(path))


def write_resolved_scenario(name_or_path: str, out_path: Path, **overrides) -> Path:
    """The scenario with its overrides as one TOML file (run folders: what exactly was flown)."""
    from sim_bridge.toml_write import dumps
    _, data = scenario_data(name_or_path, **overrides)
    out_path.write_text(dumps(data))
    return out_path
