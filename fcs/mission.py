"""The flight computer's mission: what it reads of a scenario file, and nothing of the plant.

A scenario TOML (see sim_bridge/scenarios/) holds both sides. The flight computer reads only
`name`, `duration_s`, `dt_s`, `[commands]` (the raw altitude and speed steps) and `[fcs]` (gain
overrides, estimator); the plant-side tables (`plant`, `initial`, `sensors`, `actuators`,
`plant_substeps`, `description`) are accepted and not checked here, with two hints read: the
flight computer was built for the hardware it flies, so `[sensors] preset` selects its sensor
datasheet and the `[actuators]` table its actuator figures (fcs.hardware), unless `[fcs.datasheet]`
/ `[fcs.actuators]` name a preset of their own (their other keys override either way). Every key the flight computer reads is checked, and
errors name the key. `sim_bridge.scenario` builds on these functions, so both sides parse a file
the same way.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from fcs.config import ConfigError, FcsConfig, load_config
from fcs.control.commands import CommandSchedule
from fcs.hardware import ACTUATORS, DATASHEETS, PLANT_ACTUATOR_KEYS

PLANT_SIDE_KEYS = frozenset({"description", "plant", "initial", "sensors", "actuators", "plant_substeps"})
FCS_SIDE_KEYS = frozenset({"name", "duration_s", "dt_s", "commands", "fcs"})


class MissionError(ValueError):
    """A mission or scenario value that cannot be used; the message names the key."""


@dataclass(frozen=True)
class Mission:
    name: str
    duration_s: float
    dt_s: float
    schedule: CommandSchedule
    fcs: FcsConfig

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s / self.dt_s))


def number(key: str, v, lo: float = -math.inf, hi: float = math.inf, positive: bool = False) -> float:
    """v as a finite float within [lo, hi] (and > 0 if positive), else MissionError naming key."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise MissionError(f"{key} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise MissionError(f"{key} must be positive, got {v!r}")
    if not lo <= v <= hi:
        raise MissionError(f"{key} = {v!r} is outside [{lo}, {hi}]")
    return float(v)


def table(d: dict, key: str, known: set[str] | frozenset[str]) -> dict:
    """The sub-table d[key] ({} if absent), refusing keys outside `known`."""
    t = d.get(key, {})
    if not isinstance(t, dict):
        raise MissionError(f"[{key}] must be a table")
    for k in t:
        if k not in known:
            raise MissionError(f"unknown key {key}.{k}; known: {', '.join(sorted(known))}")
    return t


def _steps(key: str, v) -> tuple[tuple[float, float], ...]:
    if not isinstance(v, list):
        raise MissionError(f"{key} must be a list of [t_s, size] pairs")
    out = []
    for i, item in enumerate(v):
        if not (isinstance(item, list) and len(item) == 2):
            raise MissionError(f"{key}[{i}] must be a [t_s, size] pair, got {item!r}")
        out.append((number(f"{key}[{i}].t_s", item[0], 0.0), number(f"{key}[{i}].size", item[1])))
    return tuple(out)


def mission_from_dict(d: dict) -> Mission:
    """The flight computer's part of a scenario dict; unknown top-level keys are refused."""
    for k in d:
        if k not in FCS_SIDE_KEYS | PLANT_SIDE_KEYS:
            raise MissionError(f"unknown key {k!r}; known: {', '.join(sorted(FCS_SIDE_KEYS | PLANT_SIDE_KEYS))}")
    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise MissionError("name must be a non-empty string")
    duration = number("duration_s", d.get("duration_s", 60.0), 0.0, 3600.0, positive=True)
    dt = number("dt_s", d.get("dt_s", 0.001), 0.0, 0.05, positive=True)
    cmd = table(d, "commands", {"altitude_steps", "speed_steps"})
    schedule = CommandSchedule(altitude_steps=_steps("commands.altitude_steps", cmd.get("altitude_steps", [])),
                               speed_steps=_steps("commands.speed_steps", cmd.get("speed_steps", [])))
    over = d.get("fcs", {})
    if not isinstance(over, dict):
        raise MissionError("[fcs] must be a table")
    over = _with_hardware_hints(dict(over), d)
    over.setdefault("dt_s", dt)
    if over["dt_s"] != dt:
        raise MissionError("fcs.dt_s must equal dt_s (the controller runs once per plant step)")
    try:
        cfg = load_config(over)
    except ConfigError as exc:
        raise MissionError(f"fcs: {exc}") from exc
    return Mission(name, duration, dt, schedule, cfg)


def _with_hardware_hints(over: dict, d: dict) -> dict:
    """[fcs] overrides with the datasheet and actuator defaults the plant-side tables imply."""
    sens, act = d.get("sensors", {}), d.get("actuators", {})
    hint = sens.get("preset") if isinstance(sens, dict) else None
    ds = over.get("datasheet", {})
    if isinstance(ds, dict) and "preset" not in ds and hint in DATASHEETS and hint != "ideal":
        over["datasheet"] = {"preset": hint, **ds}
    fa = over.get("actuators", {})
    if isinstance(act, dict) and act and isinstance(fa, dict) and "preset" not in fa:
        preset = act.get("preset", "ideal")
        implied: dict = {"preset": preset} if preset in ACTUATORS else {}
        for key, (name, scale) in PLANT_ACTUATOR_KEYS.items():
            if key in act:
                v = act[key]
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise MissionError(f"actuators.{key} must be a number, got {v!r}")
                implied[name] = float(v) * scale
        over["actuators"] = {**implied, **fa}
    return over


def read_toml(path: str | Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise MissionError(f"cannot read {path}: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise MissionError(f"cannot parse {path}: {exc}") from exc


def load_mission(path: str | Path, duration_s: float | None = None) -> Mission:
    """The mission of the scenario TOML at `path` (optionally with another duration)."""
    d = read_toml(path)
    if duration_s is not None:
        d["duration_s"] = duration_s
    return mission_from_dict(d)
