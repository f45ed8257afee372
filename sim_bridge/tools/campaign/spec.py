"""A campaign spec (TOML): what to fly, how often, what varies, and what counts as a pass.

  [campaign]
  name = "box-fig6"        # default: the spec file's name
  base = "fig6"            # built-in scenario or a scenario TOML (relative to the spec file)
  runs = 1000
  seed = 1
  mode = "inprocess"       # or "lockstep": each run as the two processes over MAVLink
  description = "..."

  [scenario]               # optional overrides of the base scenario, same tables (e.g. duration_s = 5.0)

  [[dispersion]] ...       # sim_bridge.tools.campaign.dispersions
  [[criterion]] ...        # sim_bridge.tools.campaign.criteria

  [metrics]
  elevator_rate_from_s = 1.0

  [report]
  worst = 10               # worst runs listed (and written as re-flyable TOMLs) per criterion
  history_rate_hz = 10     # decimated time history kept per run for the envelope plots
  worst_by = "<criterion name>"   # whose worst run the envelopes overlay (default: the first)

Every key is checked and every error names it (`SpecError`); sim_bridge.tools.campaign.derive then checks
each dispersion's extremes and every run's scenario with the scenario loader before any run starts.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from fcs.law.values import ScenarioError, read_toml
from sim_bridge.tools.campaign.criteria import Criterion, CriterionError, parse_criterion
from sim_bridge.tools.campaign.dispersions import Dispersion, DispersionError, parse_dispersion
from sim_bridge.tools.campaign.run_metrics import DEFAULT_ELEVATOR_RATE_FROM_S, KNOWN_METRICS
from sim_bridge.tools.scenario import scenario_path

MODES = ("inprocess", "lockstep")
TOP_KEYS = {"campaign", "scenario", "dispersion", "criterion", "metrics", "report"}
CAMPAIGN_KEYS = {"name", "base", "runs", "seed", "mode", "description"}
REPORT_KEYS = {"worst", "history_rate_hz", "worst_by"}
METRICS_KEYS = {"elevator_rate_from_s"}
MAX_RUNS = 10_000_000
FIXED_COLUMNS = ("run", "seed", "pass", "error", "wall_s", "flight_wall_s", "cpu_s", "worker", "worker_pid")


class SpecError(ValueError):
    """A campaign spec that cannot be used; the message names the key."""


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    description: str
    base_ref: str                # as written in the spec
    base_raw: dict               # the base scenario's tables as read
    base: dict                   # ... with the [scenario] overrides applied
    runs: int
    seed: int
    mode: str
    dispersions: tuple[Dispersion, ...]
    criteria: tuple[Criterion, ...]
    elevator_rate_from_s: float
    worst: int
    history_rate_hz: float
    worst_by: str
    raw: dict                    # the spec's tables as read (stored with the campaign, hashed)

    @property
    def digest(self) -> str:
        """A hash of everything that decides the runs' scenarios and results."""
        blob = json.dumps({"spec": self.raw, "base": self.base_raw}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()

    def dispersion_columns(self) -> list[str]:
        return [c for d in self.dispersions for c in d.columns()]

    def criterion(self, name: str) -> Criterion:
        return next(c for c in self.criteria if c.name == name)


def _table(d: dict, key: str, known: set) -> dict:
    t = d.get(key, {})
    if not isinstance(t, dict):
        raise SpecError(f"[{key}] must be a table")
    for k in t:
        if k not in known:
            raise SpecError(f"unknown key {key}.{k}; known: {', '.join(sorted(known))}")
    return t


def _int(key: str, v, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise SpecError(f"{key} must be an integer in {lo}..{hi}, got {v!r}")
    return v


def _positive(key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise SpecError(f"{key} must be a positive number, got {v!r}")
    return float(v)


def deep_merge(base: dict, over: dict) -> dict:
    """A copy of `base` with the tables of `over` merged in recursively (values replace)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def resolve_base(ref: str, spec_dir: Path | None) -> Path:
    """A built-in scenario name, or a TOML path (relative paths: from the spec file's folder)."""
    p = Path(ref)
    if spec_dir is not None and (p.suffix == ".toml" or "/" in ref) and not p.is_absolute():
        p = spec_dir / p
        ref = str(p)
    try:
        return scenario_path(ref)
    except ScenarioError as exc:
        raise SpecError(f"campaign.base: {exc}") from exc


def parse_spec(raw: dict, default_name: str = "campaign", spec_dir: Path | None = None,
               base_raw: dict | None = None) -> CampaignSpec:
    """The spec's tables (parsed TOML) checked; `base_raw` replaces reading the base (resume)."""
    if not isinstance(raw, dict):
        raise SpecError("a campaign spec must be a table")
    for k in raw:
        if k not in TOP_KEYS:
            raise SpecError(f"unknown key {k!r}; known: {', '.join(sorted(TOP_KEYS))}")
    c = _table(raw, "campaign", CAMPAIGN_KEYS)
    name = c.get("name", default_name)
    if not isinstance(name, str) or not name or any(ch in name for ch in "/\\ \t\n"):
        raise SpecError(f"campaign.name must be a non-empty string without spaces or slashes, got {name!r}")
    description = c.get("description", "")
    if not isinstance(description, str):
        raise SpecError("campaign.description must be a string")
    if "base" not in c or not isinstance(c["base"], str):
        raise SpecError("campaign.base is required: a built-in scenario name (fig2..fig7) or a scenario TOML")
    if "runs" not in c:
        raise SpecError("campaign.runs is required (a positive integer)")
    runs = _int("campaign.runs", c["runs"], 1, MAX_RUNS)
    seed = _int("campaign.seed", c.get("seed", 0), 0, 2 ** 63 - 1)
    mode = c.get("mode", "inprocess")
    if mode not in MODES:
        raise SpecError(f"campaign.mode must be one of {', '.join(MODES)}, got {mode!r} (real-time runs are "
                        "not reproducible and are not campaign runs)")
    if base_raw is None:
        base_raw = read_toml(resolve_base(c["base"], spec_dir))
    over = raw.get("scenario", {})
    if not isinstance(over, dict):
        raise SpecError("[scenario] must be a table of scenario overrides")
    base = deep_merge(base_raw, over)
    disp_t = raw.get("dispersion", [])
    crit_t = raw.get("criterion", [])
    if not isinstance(disp_t, list) or not isinstance(crit_t, list):
        raise SpecError("dispersion and criterion must be arrays of tables ([[dispersion]], [[criterion]])")
    try:
        dispersions = tuple(parse_dispersion(i, t) for i, t in enumerate(disp_t))
        criteria = tuple(parse_criterion(i, t) for i, t in enumerate(crit_t))
    except (DispersionError, CriterionError) as exc:
        raise SpecError(str(exc)) from exc
    _check_unique(dispersions, criteria)
    m = _table(raw, "metrics", METRICS_KEYS)
    rate_from = m.get("elevator_rate_from_s", DEFAULT_ELEVATOR_RATE_FROM_S)
    if isinstance(rate_from, bool) or not isinstance(rate_from, (int, float)) or not rate_from >= 0:
        raise SpecError(f"metrics.elevator_rate_from_s must be a number >= 0, got {rate_from!r}")
    r = _table(raw, "report", REPORT_KEYS)
    worst = _int("report.worst", r.get("worst", 10), 0, 1000)
    hist_rate = _positive("report.history_rate_hz", r.get("history_rate_hz", 10.0))
    worst_by = r.get("worst_by", criteria[0].name if criteria else "")
    if criteria and worst_by not in {cr.name for cr in criteria}:
        raise SpecError(f"report.worst_by must name a criterion ({', '.join(cr.name for cr in criteria)}), "
                        f"got {worst_by!r}")
    return CampaignSpec(name, description, c["base"], base_raw, base, runs, seed, mode, dispersions, criteria,
                        float(rate_from), worst, hist_rate, worst_by, copy.deepcopy(raw))


def _check_unique(dispersions, criteria) -> None:
    seen_cols: dict[str, str] = {}
    set_targets: dict[tuple, str] = {}
    reserved = set(FIXED_COLUMNS) | set(KNOWN_METRICS)
    for d in dispersions:
        for col in d.columns():
            if col in seen_cols or col in reserved:
                raise SpecError(f"{d.label}: column name {col!r} is already used "
                                f"({seen_cols.get(col, 'a fixed or metric column')}); give it another name")
            seen_cols[col] = d.label
        if d.op == "set":
            for tgt in d.targets():
                if tgt in set_targets:
                    raise SpecError(f"{d.label}: sets the same key as {set_targets[tgt]}")
                set_targets[tgt] = d.label
    names = set()
    for cr in criteria:
        if cr.name in names:
            raise SpecError(f"criterion[{cr.index}] ({cr.metric}): name {cr.name!r} is used twice; give one a name")
        names.add(cr.name)


def builtin_specs() -> list[str]:
    folder = resources.files("sim_bridge.tools.campaign") / "specs"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def spec_file(name_or_path: str | Path) -> Path:
    """A spec file by path, or a built-in spec by name (sim_bridge/tools/campaign/specs/, e.g. box-fig6)."""
    path = Path(name_or_path)
    if path.is_file() or path.suffix == ".toml" or str(name_or_path) not in builtin_specs():
        return path
    return Path(str(resources.files("sim_bridge.tools.campaign") / "specs" / f"{name_or_path}.toml"))


def load_spec(path: str | Path) -> CampaignSpec:
    path = spec_file(path)
    try:
        raw = tomllib.loads(path.read_text())
    except OSError as exc:
        raise SpecError(f"cannot read {path}: {exc.strerror} (built-in specs: {', '.join(builtin_specs())})") \
            from exc
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"cannot parse {path}: {exc}") from exc
    except ScenarioError as exc:
        raise SpecError(str(exc)) from exc
    try:
        return parse_spec(raw, path.stem.replace(" ", "_"), path.parent)
    except ScenarioError as exc:   # the base scenario file could not be read
        raise SpecError(f"campaign.base: {exc}") from exc
