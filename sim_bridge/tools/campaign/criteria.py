"""Pass criteria of a campaign: a metric and its limits, judged on every run.

  [[criterion]]
  metric = "altitude_settling_time_s"   # any name of run_metrics.KNOWN_METRICS
  max = 45.0                            # and/or min = ...; or abs_max = ...; or equals = false
  missing = "fail"                      # a metric a run does not have (never settled: None) fails
  name = "h settles"                    # optional; the results column is pass_<name> (default metric)

A limit may be per run, from another metric of the same run, and a criterion may apply to some runs only:

  [[criterion]]
  name = "slow_down_settles"
  metric = "speed_settling_time_s"
  max = {metric = "speed_settling_drag_bound_s", scale = 1.15, offset = 2.0}   # 1.15 x bound + 2 s
  when = {metric = "speed_step_fps", below = 0.0}                               # slow-downs only

`when` takes `above` and/or `below` (strict); a run it leaves out is not judged by the criterion (its
pass_<name> is empty, it counts neither way). A per-run limit whose metric a run lacks fails the run.
`badness` orders the runs for "the worst runs" of a criterion (larger is worse): the value for a
max limit (value - limit for a per-run one), minus the value for a min limit, |value| for abs_max, 1/0
for equals; a missing value that fails is the worst of all, a run the criterion does not apply to the least.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from fcs.law.values import is_number
from sim_bridge.tools.campaign.run_metrics import KNOWN_METRICS

_LIMIT_KEYS = ("max", "min", "abs_max", "equals")
_KNOWN = {"metric", "name", "missing", "when", *_LIMIT_KEYS}
_RUN_LIMIT_KEYS = {"metric", "scale", "offset"}
_WHEN_KEYS = {"metric", "above", "below"}
_NAME_OK = re.compile(r"^[A-Za-z0-9_.\-]+$")


class CriterionError(ValueError):
    """A criterion that cannot be used; the message names the criterion and its key."""



@dataclass(frozen=True)
class RunLimit:
    """A limit of each run from one of its metrics: scale x metric + offset."""
    metric: str
    scale: float = 1.0
    offset: float = 0.0

    def value(self, metrics: dict) -> float | None:
        v = metrics.get(self.metric)
        return None if not is_number(v) else self.scale * float(v) + self.offset

    def describe(self) -> str:
        s = self.metric if self.scale == 1.0 else f"{self.scale:g} x {self.metric}"
        return s if self.offset == 0.0 else f"{s} {'+' if self.offset > 0 else '-'} {abs(self.offset):g}"


@dataclass(frozen=True)
class When:
    """The runs a criterion applies to: above < metric < below."""
    metric: str
    above: float | None = None
    below: float | None = None

    def applies(self, metrics: dict) -> bool:
        v = metrics.get(self.metric)
        if not is_number(v):
            return False
        return (self.above is None or v > self.above) and (self.below is None or v < self.below)

    def describe(self) -> str:
        if self.above is not None and self.below is not None:
            return f"{self.above:g} < {self.metric} < {self.below:g}"
        return f"{self.metric} > {self.above:g}" if self.above is not None else f"{self.metric} < {self.below:g}"


def _limit(v, metrics: dict) -> float | None:
    return v.value(metrics) if isinstance(v, RunLimit) else v


def _text(v) -> str:
    return v.describe() if isinstance(v, RunLimit) else f"{v:g}"


@dataclass(frozen=True)
class Criterion:
    index: int
    name: str
    metric: str
    max: float | RunLimit | None = None
    min: float | RunLimit | None = None
    abs_max: float | None = None
    equals: object = None
    missing: str = "fail"
    when: When | None = None

    @property
    def column(self) -> str:
        return f"pass_{self.name}"

    def describe(self) -> str:
        m = self.metric
        if self.equals is not None:
            v = str(self.equals).lower() if isinstance(self.equals, bool) else repr(self.equals)
            text = f"{m} == {v}"
        elif self.abs_max is not None:
            text = f"|{m}| <= {self.abs_max:g}"
        elif self.min is not None and self.max is not None:
            text = f"{_text(self.min)} <= {m} <= {_text(self.max)}"
        elif self.max is not None:
            text = f"{m} <= {_text(self.max)}"
        else:
            text = f"{m} >= {_text(self.min)}"
        return text if self.when is None else f"{text} when {self.when.describe()}"

    @property
    def per_run(self) -> bool:
        return isinstance(self.max, RunLimit) or isinstance(self.min, RunLimit)

    def applies(self, metrics: dict) -> bool:
        return self.when is None or self.when.applies(metrics)

    def limits(self, metrics: dict) -> tuple[float | None, float | None]:
        """(min, max) of this run; math.nan where a per-run limit's metric is missing."""
        lo, hi = _limit(self.min, metrics), _limit(self.max, metrics)
        return (math.nan if lo is None and self.min is not None else lo,
                math.nan if hi is None and self.max is not None else hi)

    def passed(self, metrics: dict) -> bool | None:
        """True or False; None if the criterion does not apply to this run (`when`)."""
        if not self.applies(metrics):
            return None
        v = metrics.get(self.metric)
        if v is None:
            return self.missing == "pass"
        if self.equals is not None:
            return v == self.equals
        if self.abs_max is not None:
            return abs(v) <= self.abs_max
        lo, hi = self.limits(metrics)
        ok = True
        if hi is not None:
            ok = ok and v <= hi              # False against NaN: a per-run limit that is missing fails
        if lo is not None:
            ok = ok and v >= lo
        return bool(ok)

    def badness(self, metrics: dict) -> float:
        if not self.applies(metrics):
            return -math.inf
        v = metrics.get(self.metric)
        if v is None:
            return math.inf if self.missing == "fail" else -math.inf
        if self.equals is not None:
            return 0.0 if v == self.equals else 1.0
        if self.abs_max is not None:
            return abs(float(v))
        lo, hi = self.limits(metrics)
        if lo is not None and math.isnan(lo) or hi is not None and math.isnan(hi):
            return math.inf
        if self.per_run:                     # the margin: runs with their own limits compare by it
            return max(float(v) - hi if hi is not None else -math.inf, lo - float(v) if lo is not None else -math.inf)
        if hi is not None and lo is not None:
            return max(float(v) - hi, lo - float(v))
        return float(v) if hi is not None else -float(v)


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
            if isinstance(limits[k], dict) and k != "abs_max":
                limits[k] = _run_limit(label, k, limits[k])
                continue
            if not is_number(limits[k]):
                raise CriterionError(f"{label}: {k} must be a finite number"
                                     f"{' or a table {metric, scale, offset}' if k != 'abs_max' else ''}, "
                                     f"got {limits[k]!r}")
            limits[k] = float(limits[k])
    if "min" in limits and "max" in limits and all(isinstance(limits[k], float) for k in ("min", "max")) \
            and not limits["min"] <= limits["max"]:
        raise CriterionError(f"{label}: bounds reversed: min = {limits['min']} is above max = {limits['max']}")
    if "equals" in limits:
        v = limits["equals"]
        ok = {"bool": isinstance(v, bool), "str": isinstance(v, str),
              "number": is_number(v), "int": is_number(v)}[kind]
        if not ok:
            raise CriterionError(f"{label}: equals must be a {kind} like the metric, got {v!r}")
    missing = t.get("missing", "fail")
    if missing not in ("fail", "pass"):
        raise CriterionError(f"{label}: missing must be 'fail' or 'pass', got {missing!r}")
    name = t.get("name", metric)
    if not isinstance(name, str) or not _NAME_OK.match(name):
        raise CriterionError(f"{label}: name must be letters, digits, '_', '.', '-' only, got {name!r}")
    when = _when(label, t["when"]) if "when" in t else None
    return Criterion(index, name, metric, limits.get("max"), limits.get("min"), limits.get("abs_max"),
                     limits.get("equals"), missing, when)


def _numeric_metric(label: str, where: str, t: dict) -> str:
    m = t.get("metric")
    if not isinstance(m, str) or m not in KNOWN_METRICS:
        raise CriterionError(f"{label}: {where}.metric must name a known metric, got {m!r}")
    if KNOWN_METRICS[m] not in ("number", "int"):
        raise CriterionError(f"{label}: {where}.metric {m} is a {KNOWN_METRICS[m]}, not a number")
    return m


def _run_limit(label: str, key: str, t: dict) -> RunLimit:
    for k in t:
        if k not in _RUN_LIMIT_KEYS:
            raise CriterionError(f"{label}: {key}: unknown key {k!r}; known: {', '.join(sorted(_RUN_LIMIT_KEYS))}")
    m = _numeric_metric(label, key, t)
    for k in ("scale", "offset"):
        if k in t and not is_number(t[k]):
            raise CriterionError(f"{label}: {key}.{k} must be a finite number, got {t[k]!r}")
    return RunLimit(m, float(t.get("scale", 1.0)), float(t.get("offset", 0.0)))


def _when(label: str, t) -> When:
    if not isinstance(t, dict):
        raise CriterionError(f"{label}: when must be a table {{metric, above, below}}, got {t!r}")
    for k in t:
        if k not in _WHEN_KEYS:
            raise CriterionError(f"{label}: when: unknown key {k!r}; known: {', '.join(sorted(_WHEN_KEYS))}")
    m = _numeric_metric(label, "when", t)
    if "above" not in t and "below" not in t:
        raise CriterionError(f"{label}: when needs above and/or below")
    for k in ("above", "below"):
        if k in t and not is_number(t[k]):
            raise CriterionError(f"{label}: when.{k} must be a finite number, got {t[k]!r}")
    above, below = (float(t[k]) if k in t else None for k in ("above", "below"))
    if above is not None and below is not None and not above < below:
        raise CriterionError(f"{label}: when: above = {above:g} is not below below = {below:g}: no run would apply")
    return When(m, above, below)
