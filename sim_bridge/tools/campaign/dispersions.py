"""Dispersions of a campaign: how one run's scenario differs from the base scenario.

Each `[[dispersion]]` of a spec targets a dotted key path of the scenario TOML (sim_bridge.tools.campaign.
keypath) and draws one value per run:

  dist = "uniform"   low, high                    U(low, high)
  dist = "normal"    mean, sigma, low, high        normal truncated to [low, high] (inverse CDF, one draw)
  dist = "integer"   low, high                    an integer in [low, high], both included (seeds)
  dist = "choice"    values [, weights]           one of the values (numbers, strings or booleans)
  dist = "box_scale" scale [, shape]              all seven Table 1 deltas (sim_bridge.plant.params.TABLE1_BOUNDS)
                                                  within +-scale x bound: shape "uniform" (default),
                                                  "normal" (sigma = scale x bound / 3, truncated at
                                                  +-scale x bound) or "corners" (each +-scale x bound)

`op` says what the drawn value does to the key: "set" (default: replaces it), "add" (added to the
base scenario's value, e.g. an offset) or "scale" (multiplies it, e.g. a sign: choice [-1, 1]).
The drawn value is what the results table records, in a column named `name` (default: the key).
Whether the resulting scenario is valid is decided by the scenario loader, so new scenario keys need
nothing here.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from fcs.law.values import is_number
from sim_bridge.plant.params import TABLE1_BOUNDS
from sim_bridge.tools.campaign.keypath import KeyPathError, format_key, get_value, parse_key, set_value

KINDS = ("uniform", "normal", "integer", "choice", "box_scale")
OPS = ("set", "add", "scale")
BOX_SHAPES = ("uniform", "normal", "corners")
_KIND_KEYS = {
    "uniform": {"low", "high"},
    "normal": {"mean", "sigma", "low", "high"},
    "integer": {"low", "high"},
    "choice": {"values", "weights"},
    "box_scale": {"scale", "shape"},
}
_COMMON = {"key", "name", "dist", "op"}


class DispersionError(ValueError):
    """A dispersion that cannot be used; the message names the dispersion and its key."""



@dataclass(frozen=True)
class Dispersion:
    index: int
    name: str
    kind: str
    parts: tuple          # key path; () for box_scale
    op: str
    params: dict

    @property
    def label(self) -> str:
        return f"dispersion[{self.index}] ({self.name})"

    @property
    def key_text(self) -> str:
        return format_key(self.parts) if self.parts else "plant.dm ... plant.dCMa"

    def describe(self) -> dict:
        """The parameters as written in the spec (for reports)."""
        p = {k: v for k, v in self.params.items() if not k.startswith("_") and k != "numeric"}
        if "weights" in p:
            p["weights"] = [round(float(w), 6) for w in p["weights"]]
        return p

    def columns(self) -> list[str]:
        if self.kind == "box_scale":
            return [f"plant.{k}" for k in TABLE1_BOUNDS]
        return [self.name]

    def targets(self) -> list[tuple]:
        """The key paths this dispersion writes."""
        if self.kind == "box_scale":
            return [("plant", k) for k in TABLE1_BOUNDS]
        return [self.parts]

    def draw(self, rng: np.random.Generator) -> dict:
        """One run's values {column: value} (Python scalars)."""
        p = self.params
        if self.kind == "uniform":
            return {self.name: float(rng.uniform(p["low"], p["high"]))}
        if self.kind == "normal":
            u = rng.uniform(p["_cdf_low"], p["_cdf_high"])
            x = p["mean"] + p["sigma"] * float(ndtri(u))
            return {self.name: float(min(max(x, p["low"]), p["high"]))}
        if self.kind == "integer":
            return {self.name: int(rng.integers(p["low"], p["high"], endpoint=True))}
        if self.kind == "choice":
            i = int(rng.choice(len(p["values"]), p=p["weights"]))
            return {self.name: p["values"][i]}
        s, shape, out = p["scale"], p["shape"], {}
        for k, bound in TABLE1_BOUNDS.items():
            b = s * bound
            if shape == "uniform":
                out[f"plant.{k}"] = float(rng.uniform(-b, b))
            elif shape == "corners":
                out[f"plant.{k}"] = float(b if rng.integers(0, 2) else -b)
            else:
                u = rng.uniform(ndtr(-3.0), ndtr(3.0))
                out[f"plant.{k}"] = float(min(max(b / 3.0 * float(ndtri(u)), -b), b))
        return out

    def probes(self) -> list[dict]:
        """The extreme values this dispersion can draw (checked against the scenario loader before
        any run: a bound outside the plant's valid range is refused even if no run happens to hit it)."""
        p = self.params
        if self.kind in ("uniform", "normal"):
            return [{self.name: float(p["low"])}, {self.name: float(p["high"])}]
        if self.kind == "integer":
            return [{self.name: p["low"]}, {self.name: p["high"]}]
        if self.kind == "choice":
            return [{self.name: v} for v in p["values"]]
        b = {k: p["scale"] * v for k, v in TABLE1_BOUNDS.items()}
        return [{f"plant.{k}": v for k, v in b.items()}, {f"plant.{k}": -v for k, v in b.items()}]

    def apply(self, scenario: dict, values: dict) -> None:
        """Write this dispersion's drawn `values` into the scenario dict (in place)."""
        if self.kind == "box_scale":
            for k in TABLE1_BOUNDS:
                set_value(scenario, ("plant", k), values[f"plant.{k}"])
            return
        v = values[self.name]
        try:
            if self.op == "set":
                set_value(scenario, self.parts, v)
                return
            base = get_value(scenario, self.parts)
            if not is_number(base):
                raise DispersionError(f"{self.label}: op {self.op!r} needs a number at {format_key(self.parts)} "
                                      f"in the base scenario, found {base!r}")
            set_value(scenario, self.parts, base + v if self.op == "add" else base * v)
        except KeyPathError as exc:
            raise DispersionError(f"{self.label}: {exc}") from exc


def _num(label: str, t: dict, key: str, integer: bool = False):
    if key not in t:
        raise DispersionError(f"{label}: {key} is required")
    v = t[key]
    if integer:
        if isinstance(v, bool) or not isinstance(v, int):
            raise DispersionError(f"{label}: {key} must be an integer, got {v!r}")
        return v
    if not is_number(v):
        raise DispersionError(f"{label}: {key} must be a finite number, got {v!r}")
    return float(v)


def _bounds(label: str, t: dict, integer: bool = False) -> tuple:
    lo, hi = _num(label, t, "low", integer), _num(label, t, "high", integer)
    if integer and not lo <= hi:
        raise DispersionError(f"{label}: bounds reversed: low = {lo} is above high = {hi}")
    if not integer and not lo < hi:
        raise DispersionError(f"{label}: bounds reversed or empty: low = {lo} must be below high = {hi}")
    return lo, hi


def _choice_params(label: str, t: dict) -> dict:
    values = t.get("values")
    if not isinstance(values, list) or not values:
        raise DispersionError(f"{label}: values must be a non-empty list")
    kinds = {("number" if is_number(v) else type(v).__name__) for v in values}
    if len(kinds) != 1 or kinds - {"number", "str", "bool"}:
        raise DispersionError(f"{label}: values must be all numbers, all strings or all booleans, got {values!r}")
    if kinds == {"number"} and any(isinstance(v, float) for v in values):
        values = [float(v) for v in values]
    weights = t.get("weights")
    if weights is None:
        w = np.full(len(values), 1.0 / len(values))
    else:
        if (not isinstance(weights, list) or len(weights) != len(values)
                or not all(is_number(x) and x >= 0 for x in weights) or sum(weights) <= 0):
            raise DispersionError(f"{label}: weights must be {len(values)} non-negative numbers with a positive sum")
        w = np.asarray(weights, dtype=float) / float(sum(weights))
    return {"values": values, "weights": w, "numeric": kinds == {"number"}}


def parse_dispersion(index: int, t: dict) -> Dispersion:
    """One [[dispersion]] table of a spec; every key is checked and errors name it."""
    if not isinstance(t, dict):
        raise DispersionError(f"dispersion[{index}] must be a table")
    kind = t.get("dist")
    key = t.get("key")
    name0 = t.get("name", key if isinstance(key, str) else ("box_scale" if kind == "box_scale" else "?"))
    label = f"dispersion[{index}] ({name0})"
    if kind not in KINDS:
        raise DispersionError(f"{label}: dist must be one of {', '.join(KINDS)}, got {kind!r}")
    known = _COMMON | _KIND_KEYS[kind]
    for k in t:
        if k not in known:
            raise DispersionError(f"{label}: unknown key {k!r}; known for dist {kind!r}: {', '.join(sorted(known))}")
    op = t.get("op", "set")
    if op not in OPS:
        raise DispersionError(f"{label}: op must be one of {', '.join(OPS)}, got {op!r}")
    if kind == "box_scale":
        if "key" in t and key != "plant":
            raise DispersionError(f"{label}: box_scale always sets plant.dm ... plant.dCMa; key must be omitted")
        if op != "set":
            raise DispersionError(f"{label}: box_scale supports op 'set' only")
        scale = _num(label, t, "scale")
        if not scale > 0:
            raise DispersionError(f"{label}: scale must be positive, got {scale}")
        shape = t.get("shape", "uniform")
        if shape not in BOX_SHAPES:
            raise DispersionError(f"{label}: shape must be one of {', '.join(BOX_SHAPES)}, got {shape!r}")
        return Dispersion(index, t.get("name", "box_scale"), kind, (), op, {"scale": scale, "shape": shape})
    if not isinstance(key, str):
        raise DispersionError(f"{label}: key is required (a dotted key path such as plant.drho)")
    try:
        parts = parse_key(key)
    except KeyPathError as exc:
        raise DispersionError(f"{label}: {exc}") from exc
    name = t.get("name", key)
    if not isinstance(name, str) or not name:
        raise DispersionError(f"{label}: name must be a non-empty string")
    if kind == "uniform":
        lo, hi = _bounds(label, t)
        params = {"low": lo, "high": hi}
    elif kind == "integer":
        lo, hi = _bounds(label, t, integer=True)
        params = {"low": lo, "high": hi}
    elif kind == "normal":
        lo, hi = _bounds(label, t)
        mean, sigma = _num(label, t, "mean"), _num(label, t, "sigma")
        if not sigma > 0:
            raise DispersionError(f"{label}: sigma must be positive, got {sigma}")
        a, b = float(ndtr((lo - mean) / sigma)), float(ndtr((hi - mean) / sigma))
        if not b - a > 1e-12:
            raise DispersionError(f"{label}: [low, high] = [{lo}, {hi}] holds no probability of "
                                  f"N({mean}, {sigma}^2)")
        params = {"low": lo, "high": hi, "mean": mean, "sigma": sigma, "_cdf_low": a, "_cdf_high": b}
    else:
        params = _choice_params(label, t)
    if op != "set" and kind == "choice" and not params["numeric"]:
        raise DispersionError(f"{label}: op {op!r} needs numeric values")
    return Dispersion(index, name, kind, parts, op, params)
