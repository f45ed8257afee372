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

from dataclasses import dataclass
from pathlib import Path

from tomli_w import dumps

from fcs.law.mission import Mission, mission_from_dict
from fcs.law.values import ScenarioError, read_toml
from fcs.runtime.process.files import write_atomic
from sim_bridge.plant.scenario import PlantScenario, builtin_names, plant_scenario_from_dict, scenario_path

__all__ = ["Scenario", "ScenarioError", "builtin_names", "load_scenario", "load_scenario_with", "scenario_data",
           "scenario_from_dict", "scenario_path", "write_resolved_scenario"]


@dataclass(frozen=True)
class Scenario:
    """Both sides of a scenario: what the plant reads (`plant_side`) and what the flight computer reads
    (`mission`). Their fields read through (sc.dt_s, sc.plant, sc.fcs, sc.schedule, sc.sensor_preset, ...)."""

    plant_side: PlantScenario
    mission: Mission
    source: str = ""  # the TOML file it was read from

    def __getattr__(self, name: str):
        if name.startswith("__") or name in ("plant_side", "mission", "source"):
            raise AttributeError(name)
        for part in (self.plant_side, self.mission):
            if hasattr(part, name):
                return getattr(part, name)
        raise AttributeError(f"Scenario has no field {name!r}")

    @property
    def uses_observer(self) -> bool:
        return self.mission.fcs.estimator != "truth"


def scenario_from_dict(d: dict, source: str = "") -> Scenario:
    """Both sides of a scenario dict, each checked by its own reader, then the checks across them."""
    plant = plant_scenario_from_dict(d)   # first: the plant's tables name their own keys when refused
    mission = mission_from_dict(d)
    if mission.fcs.estimator == "truth" and plant.sensor_suite != "full":
        raise ScenarioError("sensors.suite must be 'full' for estimator 'truth' (gamma and alpha measured)")
    return Scenario(plant, mission, source)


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


def load_scenario_with(name_or_path: str, kernels: str | None = None, **tables) -> Scenario:
    """A scenario with `tables` merged into the file's own (fcs={"estimator": ...} adds to its [fcs] table;
    a scalar such as duration_s replaces) and, if given, `kernels` ("compiled" | "reference") for both the
    law ([fcs] kernels) and the plant ([plant] kernels)."""
    path, data = scenario_data(name_or_path)
    for key, extra in tables.items():
        if isinstance(extra, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **extra}
        elif extra is not None:
            data[key] = extra
    if kernels is not None:
        data["fcs"] = {**data.get("fcs", {}), "kernels": kernels}
        data["plant"] = {**data.get("plant", {}), "kernels": kernels}
    return scenario_from_dict(data, str(path))


def write_resolved_scenario(name_or_path: str, out_path: Path, **overrides) -> Path:
    """The scenario with its overrides as one TOML file (run folders: what exactly was flown)."""
    _, data = scenario_data(name_or_path, **overrides)
    write_atomic(out_path, dumps(data))
    return out_path
