"""Checked reading of scenario and configuration values: every error names its key.

Shared by the flight computer's mission (fcs.law.mission) and the plant's part of a scenario
(sim_bridge.plant.scenario), so both sides of one TOML file are read by the same rules; the three
header keys both sides read (name, duration_s, dt_s) are checked here once.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

MAX_TOML_BYTES = 1 << 20      # a scenario is a few hundred bytes; refuse anything absurd before parsing
MAX_TOML_DEPTH = 8            # tables and arrays nested deeper than this are refused (a scenario needs 3)


class ScenarioError(ValueError):
    """A scenario or mission value that cannot be used; the message names the key."""


def is_number(v) -> bool:
    """v is a finite int or float (a bool is not a number here)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def number(key: str, v, lo: float = -math.inf, hi: float = math.inf, positive: bool = False) -> float:
    """v as a finite float within [lo, hi] (and > 0 if positive), else ScenarioError naming key."""
    if not is_number(v):
        raise ScenarioError(f"{key} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise ScenarioError(f"{key} must be positive, got {v!r}")
    if not lo <= v <= hi:
        raise ScenarioError(f"{key} = {v!r} is outside [{lo}, {hi}]")
    return float(v)


def integer(key: str, v, lo: int, hi: int) -> int:
    """v as an int within [lo, hi] (bool refused), else ScenarioError naming key."""
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ScenarioError(f"{key} must be an integer in {lo}..{hi}, got {v!r}")
    return v


def choice(key: str, v, allowed) -> str:
    """v if it is one of `allowed` (strings), else ScenarioError listing them."""
    if v not in allowed:
        raise ScenarioError(f"{key} must be one of {', '.join(allowed)}, got {v!r}")
    return v


def table(d: dict, key: str, known) -> dict:
    """The sub-table d[key] ({} if absent), refusing keys outside `known`."""
    t = d.get(key, {})
    if not isinstance(t, dict):
        raise ScenarioError(f"[{key}] must be a table")
    for k in t:
        if k not in known:
            raise ScenarioError(f"unknown key {key}.{k}; known: {', '.join(sorted(known))}")
    return t


def _depth(v, limit: int, level: int = 0) -> int:
    """Nesting depth of a parsed TOML value, without recursing past `limit`."""
    if level > limit:
        return level
    if isinstance(v, dict):
        return max((_depth(x, limit, level + 1) for x in v.values()), default=level)
    if isinstance(v, list):
        return max((_depth(x, limit, level + 1) for x in v), default=level)
    return level


def parse_toml(text: str, source: str) -> dict:
    """Parsed TOML `text`; refuses a document nested deeper than MAX_TOML_DEPTH (ScenarioError)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"cannot parse {source}: {exc}") from exc
    except RecursionError:
        raise ScenarioError(f"cannot parse {source}: nested deeper than {MAX_TOML_DEPTH} levels") from None
    if _depth(data, MAX_TOML_DEPTH) > MAX_TOML_DEPTH:
        raise ScenarioError(f"{source}: tables or arrays nested deeper than {MAX_TOML_DEPTH} levels")
    return data


def read_toml(path: str | Path) -> dict:
    """The parsed TOML file at `path` (a regular file of at most MAX_TOML_BYTES), else ScenarioError."""
    p = Path(path)
    try:
        if not p.is_file():
            raise ScenarioError(f"cannot read {path}: not a regular file")
        if p.stat().st_size > MAX_TOML_BYTES:
            raise ScenarioError(f"cannot read {path}: larger than {MAX_TOML_BYTES} bytes")
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"cannot read {path}: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"cannot read {path}: not UTF-8 text ({exc.reason})") from exc
    return parse_toml(text, str(path))


# -- the header keys both sides of a scenario read ---------------------------------------------------
MAX_STEPS = 3_600_000          # preallocated histories: one hour at 1 kHz
DT_RANGE_S = (1.0e-4, 0.05)    # 10 kHz .. 20 Hz; 1 / dt_s must be a whole number of Hz (the executive's base rate)
_NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.+")


def scenario_header(d: dict) -> tuple[str, float, float]:
    """(name, duration_s, dt_s) of a scenario dict, checked: the name is a plain file name (it names run
    folders and plots: letters, digits, _ - . +, no '..', at most 64 characters), 1 / dt_s is a whole
    number of Hz within DT_RANGE_S, and the run has at most MAX_STEPS steps."""
    name = d.get("name")
    if (not isinstance(name, str) or not 1 <= len(name) <= 64 or not set(name) <= _NAME_CHARS
            or ".." in name or name.startswith(".")):
        raise ScenarioError(f"name must be 1-64 characters of letters, digits, _ - . + (a file name, no '..'), "
                            f"got {name!r}")
    duration = number("duration_s", d.get("duration_s", 60.0), 0.0, 3600.0, positive=True)
    dt = number("dt_s", d.get("dt_s", 0.001), *DT_RANGE_S)
    rate = round(1.0 / dt)
    if abs(rate * dt - 1.0) > 1e-9 or 1_000_000_000 % rate:
        raise ScenarioError(f"dt_s = {dt!r} s: 1 / dt_s = {1.0 / dt:.6g} Hz must be a whole number of Hz "
                            f"that divides 1e9 (the executive's base period is a whole number of ns)")
    if round(duration / dt) > MAX_STEPS:
        raise ScenarioError(f"duration_s / dt_s = {round(duration / dt)} steps is above {MAX_STEPS} "
                            f"(the run's histories are preallocated)")
    return name, duration, dt
