"""Scenarios: small TOML files that say what to fly (section VII and users' own), both sides joined.

A scenario gives the plant (preset and/or individual Table 1 deltas), the initial-state offsets
from the nominal trim, the raw command steps, the estimator, the sensor suite, the duration and
the time step, and optional flight-computer gain overrides ([fcs] tables, same keys as
fcs.law.config.FcsConfig). Each side reads its own part with the same checked readers: the flight
computer its mission (fcs.law.mission), the plant its vehicle (sim_bridge.plant.scenario); this module
joins them for the tools and checks what involves both (a full-state estimator needs the full sensor
suite). The paper's scenarios and the others ship in sim_bridge/scenarios/. Every key is checked
before anything runs; errors name the key.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from fcs.law.config import FcsConfig
from fcs.law.control.commands import CommandSchedule
from fcs.law.mission import Mission, mission_from_dict
from fcs.law.values import ScenarioError, read_toml
from sim_bridge.plant.params import PlantParams
from sim_bridge.plant.scenario import PlantScenario, builtin_names, plant_scenario_from_dict, scenario_path
from sim_bridge.tools.toml_write import dumps

__all__ = ["Scenario", "ScenarioError", "builtin_names", "load_scenario", "scenario_data", "scenario_from_dict",
           "scenario_path", "write_resolved_scenario"]


@dataclass(frozen=True)
class Scenario:
    """Both sides of a scenario: the plant's fields (PlantScenario) plus the mission's schedule and config."""

    name: str
    description: str = ""
    duration_s: float = 60.0
    dt_s: float = 0.001
    plant_substeps: int = 1
    plant: PlantParams = field(default_factory=PlantParams)
    plant_preset: str = "nominal"
    initial_offsets: dict = field(default_factory=dict)
    schedule: CommandSchedule = field(default_factory=CommandSchedule)
    fcs: FcsConfig = field(default_factory=FcsConfig)
    sensor_suite: str = "full"
    sensor_preset: str = "ideal"
    sensor_seed: int = 1
    source: str = ""  # the TOML file it was read from

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s / self.dt_s))

    @property
    def uses_observer(self) -> bool:
        return self.fcs.estimator != "truth"

    @property
    def plant_side(self) -> PlantScenario:
        """What the plant process reads of this scenario."""
        names = {f.name for f in fields(PlantScenario)}
        return PlantScenario(**{k: getattr(self, k) for k in names})

    @property
    def mission(self) -> Mission:
        """What the flight computer reads of this scenario."""
        return Mission(self.name, self.duration_s, self.dt_s, self.schedule, self.fcs)

    def initial_inputs(self) -> np.ndarray:
        return self.plant_side.initial_inputs()

    def initial_state(self) -> np.ndarray:
        return self.plant_side.initial_state()


def scenario_from_dict(d: dict, source: str = "") -> Scenario:
    """Both sides of a scenario dict, each checked by its own reader, then the checks across them."""
    mission = mission_from_dict(d)
    plant = plant_scenario_from_dict(d)
    if mission.fcs.estimator == "truth" and plant.sensor_suite != "full":
        raise ScenarioError("sensors.suite must be 'full' for estimator 'truth' (gamma and alpha measured)")
    side = {f.name: getattr(plant, f.name) for f in fields(PlantScenario)}
    return Scenario(**side, schedule=mission.schedule, fcs=mission.fcs, source=source)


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
    _, data = scenario_data(name_or_path, **overrides)
    out_path.write_text(dumps(data))
    return out_path
