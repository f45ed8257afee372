"""The flight computer's mission: what it reads of a scenario file, and nothing of the plant.

A scenario TOML (see sim_bridge/scenarios/) holds both sides. The flight computer reads only
`name`, `duration_s`, `dt_s`, `[commands]` (the raw altitude and speed steps) and `[fcs]` (gain
overrides, estimator); the plant-side tables (`plant`, `initial`, `sensors`, `actuators`,
`plant_substeps`, `description`) are accepted and not checked here (the header keys name,
duration_s and dt_s are read by fcs.law.values.scenario_header for both sides), with two hints
read: the flight computer was built for the hardware it flies, so `[sensors] preset` selects its
sensor datasheet and the `[actuators]` table its actuator figures (fcs.law.hardware), unless
`[fcs.datasheet]` / `[fcs.actuators]` name a preset of their own (their other keys override either way). Every key the flight computer reads is checked, and
errors name the key. `sim_bridge.plant.scenario` reads the plant's part with the same checked readers
(fcs.law.values), and `sim_bridge.tools.scenario` joins the two.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fcs.law.config import ConfigError, FcsConfig, load_config
from fcs.law.control.commands import CommandSchedule
from fcs.law.hardware import ACTUATORS, DATASHEETS, PLANT_ACTUATOR_KEYS
from fcs.law.values import ScenarioError, number, read_toml, scenario_header, table

PLANT_SIDE_KEYS = frozenset({"description", "plant", "initial", "sensors", "actuators", "plant_substeps"})
FCS_SIDE_KEYS = frozenset({"name", "duration_s", "dt_s", "commands", "fcs"})

# The command steps must stay inside the model's envelope (sim_bridge's divergence limits).
MAX_ALTITUDE_OFFSET_FT = 20000.0
MAX_SPEED_OFFSET_FPS = 3000.0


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


def _steps(key: str, v, limit: float) -> tuple[tuple[float, float], ...]:
    """[t_s, size] pairs; the command never leaves +-limit of its start (the model's envelope)."""
    if not isinstance(v, list):
        raise ScenarioError(f"{key} must be a list of [t_s, size] pairs")
    out = []
    total = 0.0
    for i, item in enumerate(v):
        if not (isinstance(item, list) and len(item) == 2):
            raise ScenarioError(f"{key}[{i}] must be a [t_s, size] pair, got {item!r}")
        t = number(f"{key}[{i}].t_s", item[0], 0.0, 3600.0)
        size = number(f"{key}[{i}].size", item[1], -limit, limit)
        total += size
        if abs(total) > limit:
            raise ScenarioError(f"{key}: the command reaches {total:+g} from its start, outside +-{limit:g} "
                                f"(the model's envelope)")
        out.append((t, size))
    return tuple(out)


def mission_from_dict(d: dict) -> Mission:
    """The flight computer's part of a scenario dict; unknown top-level keys are refused."""
    for k in d:
        if k not in FCS_SIDE_KEYS | PLANT_SIDE_KEYS:
            raise ScenarioError(f"unknown key {k!r}; known: {', '.join(sorted(FCS_SIDE_KEYS | PLANT_SIDE_KEYS))}")
    name, duration, dt = scenario_header(d)
    cmd = table(d, "commands", {"altitude_steps", "speed_steps"})
    schedule = CommandSchedule(
        altitude_steps=_steps("commands.altitude_steps", cmd.get("altitude_steps", []), MAX_ALTITUDE_OFFSET_FT),
        speed_steps=_steps("commands.speed_steps", cmd.get("speed_steps", []), MAX_SPEED_OFFSET_FPS))
    over = d.get("fcs", {})
    if not isinstance(over, dict):
        raise ScenarioError("[fcs] must be a table")
    over = _with_hardware_hints(dict(over), d)
    over.setdefault("dt_s", dt)
    if over["dt_s"] != dt:
        raise ScenarioError("fcs.dt_s must equal dt_s (the controller runs once per plant step)")
    try:
        cfg = load_config(over)
    except ConfigError as exc:
        raise ScenarioError(f"fcs: {exc}") from exc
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
                    raise ScenarioError(f"actuators.{key} must be a number, got {v!r}")
                implied[name] = float(v) * scale
        over["actuators"] = {**implied, **fa}
    return over


def load_mission(path: str | Path, duration_s: float | None = None) -> Mission:
    """The mission of the scenario TOML at `path` (optionally with another duration)."""
    d = read_toml(path)
    if duration_s is not None:
        d["duration_s"] = duration_s
    return mission_from_dict(d)
