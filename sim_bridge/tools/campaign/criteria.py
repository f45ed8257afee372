"""Pass criteria of a campaign: a metric and its limits, judged on every run.

  [[criterion]]
  metric = "altitude_settling_time_s"   # any name of run_metrics.KNOWN_METRICS
  max = 45.0                            # and/or min = ...; or abs_max = ...; or equals = false
  missing = "fail"                      # a metric a run does not have (never settled: None) fails
  name = "h settles"                    # optional; the results column is pass_<name> (default metric)

`badness` orders the runs for "the worst runs" of a criterion (larger is worse): the value for a
max limit, minus the value for a min limit, |value| for abs_max, 1/0 for equals; a missing value that
fails is the worst of all.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from sim_bridge.tools.campaign.run_metrics import KNOWN_METRICS

_LIMIT_KEYS = ("max", "min", "abs_max", "equals")
_KNOWN = {"metric", "name", "missing", *_LIMIT_KEYS}
_NAME_OK = re.compile(r"^[A-Za-z0-9_.\-]+$")


class CriterionError(ValueError):
    """A criterion that cannot be used; the message names the criterion and its key."""


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class Criterion:
    index: int
    name: str
    metric: str
    max: float | None = None
    min: float | None = None
    abs_max: float | None = None
    equals: object = None
    missing: str = "fail"

    @property
    def column(self) -> str:
        return f"pass_{self.name}"

    def describe(self) -> str:
        m = self.metric
        if self.equals is not None:
            v = str(self.equals).lower() if isinstance(self.equals, bool) else repr(self.equals)
            return f"{m} == {v}"
        if self.abs_max is not None:
            return f"|{m}| <= {self.abs_max:g}"
        if self.min is not None and self.max is not None:
            return f"{self.min:g} <= {m} <= {self.max:g}"
        if self.max is not None:
            return f"{m} <= {self.max:g}"
        return f"{m} >= {self.min:g}"

    def passed(self, metrics: dict) -> bool:
        v = metrics.get(self.metric)
        if v is None:
            return self.missing == "pass"
        if self.equals is not None:
            return v == self.equals
        if self.abs_max is not None:
            return abs(v) <= self.abs_max
        ok = True
        if self.max is not None:
            ok = ok and v <= self.max
        if self.min is not None:
            ok = ok and v >= self.min
        return bool(ok)

    def badness(self, metrics: dict) -> float:
        v = metrics.get(self.metric)
        if v is None:
            return math.inf if self.missing == "fail" else -math.inf
        if self.equals is not None:
            return 0.0 if v == self.equals else 1.0
        if self.abs_max is not None:
            return abs(float(v))
        if self.max is not None and self.min is not None:
            return max(float(v) - self.max, self.min - float(v))
        return float(v) if self.max is not None else -float(v)


def parse_criterion(index: int, t: dict) -> Criterion:
    if not isinstance(t, dict):
        raise CriterionError(f"criterion[{index}] must be a table")
    metric = t.get("metric")
    label = f"criterion[{index}] ({metric if isinstance(metric, str) else '?'})"
    for k in t:
        if k not in _KNOWN:
            raise CriterionError(f"{label}: unknown key {k!r}; known: {', '.join(sorted(_KNOWN))}")
    if not isinstance(metric, str):
        raise CriterionError(f"criterion[{index}]: metric is required")
    if metric not in KNOWN_METRICS:
        raise CriterionError(f"{label}: unknown metric {metric!r}; known: {', '.join(sorted(KNOWN_METRICS))}")
    kind = KNOWN_METRICS[metric]
    limits = {k: t[k] for k in _LIMIT_KEYS if k in t}
    if not limits:
        raise CriterionError(f"{label}: give a limit: max, min (or both), abs_max or equals")
    if "equals" in limits and len(limits) > 1 or "abs_max" in limits and len(limits) > 1:
        raise CriterionError(f"{label}: equals and abs_max cannot be combined with other limits")
    for k in ("max", "min", "abs_max"):
        if k in limits:
            if kind not in ("number", "int"):
                raise CriterionError(f"{label}: {k} needs a numeric metric; {metric} is a {kind}")
            if not _number(limits[k]):
                raise CriterionError(f"{label}: {k} must be a finite number, got {limits[k]!r}")
            limits[k] = float(limits[k])
    if "min" in limits and "max" in limits and not limits["min"] <= limits["max"]:
        raise CriterionError(f"{label}: bounds reversed: min = {limits['min']} is above max = {limits['max']}")
    if "equals" in limits:
        v = limits["equals"]
        ok = {"bool": isinstance(v, bool), "str": isinstance(v, str),
              "number": _number(v), "int": _number(v)}[kind]
        if not ok:
            raise CriterionError(f"{label}: equals must be a {kind} like the metric, got {v!r}")
    missing = t.get("missing", "fail")
    if missing not in ("fail", "pass"):
        raise CriterionError(f"{label}: missing must be 'fail' or 'pass', got {missing!r}")
    name = t.get("name", metric)
    if not isinstance(name, str) or not _NAME_OK.match(name):
        raise CriterionError(f"{label}: name must be letters, digits, '_', '.', '-' only, got {name!r}")
    return Criterion(index, name, metric, limits.get("max"), limits.get("min"), limits.get("abs_max"),
                     limits.get("equals"), missing)
