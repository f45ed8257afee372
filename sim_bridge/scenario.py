"""Scenarios: small TOML files that say what to fly (section VII and users' own).

A scenario gives the plant (preset and/or individual Table 1 deltas), the initial-state offsets
from the nominal trim, the raw command steps, the estimator, the sensor suite, the duration and
the time step, and optional flight-computer gain overrides ([fcs] tables, same keys as
fcs.config.FcsConfig). The six paper scenarios ship in sim_bridge/scenarios/. Every key is checked
before anything runs; errors name the key.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from fcs.config import ConfigError, FcsConfig, load_config
from fcs.control.commands import CommandSchedule
from sim_bridge.params import PARAM_NAMES, PlantParams, plant_params
from sim_bridge.plant_sim import SUITES
from sim_bridge.trim import H_TRIM_FT, V_TRIM_FPS, trim


class ScenarioError(ValueError):
    """A scenario that cannot run; the message names the key."""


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
    fcs_overrides: dict = field(default_factory=dict)
    sensor_suite: str = "full"
    sensor_preset: str = "ideal"
    sensor_seed: int = 1
    source: str = ""

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s / self.dt_s))

    @property
    def uses_observer(self) -> bool:
        return self.fcs.estimator != "truth"

    def initial_state(self) -> np.ndarray:
        """Nominal trim (V = 15060 ft/s, h = 110000 ft) plus the scenario's offsets."""
        x0 = trim(PlantParams(), V_TRIM_FPS, H_TRIM_FT).state()
        for key, value in self.initial_offsets.items():
            idx = OFFSET_KEYS[key]
            x0[idx] += math.radians(value) if key.endswith(("_deg", "_degps")) else value
        return x0


def _table(d: dict, key: str, known: set[str]) -> dict:
    t = d.get(key, {})
    if not isinstance(t, dict):
        raise ScenarioError(f"[{key}] must be a table")
    for k in t:
        if k not in known:
            raise ScenarioError(f"unknown key {key}.{k}; known: {', '.join(sorted(known))}")
    return t


def _number(key: str, v, lo: float = -math.inf, hi: float = math.inf, positive=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{key} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise ScenarioError(f"{key} must be positive, got {v!r}")
    if not lo <= v <= hi:
        raise ScenarioError(f"{key} = {v!r} is outside [{lo}, {hi}]")
    return float(v)


def _steps(key: str, v) -> tuple[tuple[float, float], ...]:
    if not isinstance(v, list):
        raise ScenarioError(f"{key} must be a list of [t_s, size] pairs")
    out = []
    for i, item in enumerate(v):
        if not (isinstance(item, list) and len(item) == 2):
            raise ScenarioError(f"{key}[{i}] must be a [t_s, size] pair, got {item!r}")
        out.append((_number(f"{key}[{i}].t_s", item[0], 0.0), _number(f"{key}[{i}].size", item[1])))
    return tuple(out)


def scenario_from_dict(d: dict, source: str = "") -> Scenario:
    top = {"name", "description", "duration_s", "dt_s", "plant_substeps", "plant", "initial",
           "commands", "fcs", "sensors"}
    for k in d:
        if k not in top:
            raise ScenarioError(f"unknown key {k!r}; known: {', '.join(sorted(top))}")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise ScenarioError("name must be a non-empty string")
    duration = _number("duration_s", d.get("duration_s", 60.0), 0.0, 3600.0, positive=True)
    dt = _number("dt_s", d.get("dt_s", 0.001), 0.0, 0.05, positive=True)
    substeps = d.get("plant_substeps", 1)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or not 1 <= substeps <= 100:
        raise ScenarioError(f"plant_substeps must be an integer in 1..100, got {substeps!r}")
    plant_t = _table(d, "plant", {"preset", *PARAM_NAMES})
    preset = plant_t.get("preset", "nominal")
    overrides = {k: v for k, v in plant_t.items() if k != "preset"}
    for k, v in overrides.items():
        if not isinstance(v, bool):
            _number(f"plant.{k}", v)
    try:
        plant = plant_params(preset, **overrides)
    except ValueError as exc:
        raise ScenarioError(f"plant: {exc}") from exc
    init_t = _table(d, "initial", set(OFFSET_KEYS))
    offsets = {k: _number(f"initial.{k}", v) for k, v in init_t.items()}
    cmd_t = _table(d, "commands", {"altitude_steps", "speed_steps"})
    schedule = CommandSchedule(altitude_steps=_steps("commands.altitude_steps", cmd_t.get("altitude_steps", [])),
                               speed_steps=_steps("commands.speed_steps", cmd_t.get("speed_steps", [])))
    fcs_over = d.get("fcs", {})
    fcs_over = dict(fcs_over) if isinstance(fcs_over, dict) else fcs_over
    if isinstance(fcs_over, dict):
        fcs_over.setdefault("dt_s", dt)
        if fcs_over["dt_s"] != dt:
            raise ScenarioError("fcs.dt_s must equal dt_s (the controller runs once per plant step)")
    try:
        fcs_cfg = load_config(fcs_over)
    except ConfigError as exc:
        raise ScenarioError(f"fcs: {exc}") from exc
    sens_t = _table(d, "sensors", {"suite", "preset", "seed"})
    default_suite = "full" if fcs_cfg.estimator == "truth" else "air-data"
    suite = sens_t.get("suite", default_suite)
    if suite not in SUITES:
        raise ScenarioError(f"sensors.suite must be one of {', '.join(SUITES)}, got {suite!r}")
    if fcs_cfg.estimator == "truth" and suite != "full":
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
    return Scenario(name=name, description=desc, duration_s=duration, dt_s=dt, plant_substeps=substeps,
                    plant=plant, plant_preset=preset, initial_offsets=offsets, schedule=schedule,
                    fcs=fcs_cfg, fcs_overrides=fcs_over if isinstance(fcs_over, dict) else {},
                    sensor_suite=suite, sensor_preset=sens_preset, sensor_seed=seed, source=source)


def builtin_names() -> list[str]:
    folder = resources.files("sim_bridge") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str, **overrides) -> Scenario:
    """A built-in scenario by name (fig2..fig7) or a TOML file by path; top-level `overrides`
    (e.g. duration_s=10) replace the file's values before checking."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"scenario file {name_or_path} does not exist")
        text = path.read_bytes()
        source = str(path)
    else:
        names = builtin_names()
        if name_or_path not in names:
            raise ScenarioError(f"unknown scenario {name_or_path!r}; built-in: {', '.join(names)}")
        text = (resources.files("sim_bridge") / "scenarios" / f"{name_or_path}.toml").read_bytes()
        source = f"builtin:{name_or_path}"
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot parse scenario {name_or_path}: {exc}") from exc
    data.update({k: v for k, v in overrides.items() if v is not None})
    return scenario_from_dict(data, source)
