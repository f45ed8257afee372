"""Each run's exact scenario, from (spec, campaign seed, run index) alone.

run seed = SeedSequence(campaign seed, spawn_key=(run index,)) -> 63 bits; dispersion j draws from
Generator(SeedSequence(run seed, spawn_key=(j,))). So a run does not depend on the number of workers,
on the order in which runs finish, or on the other runs, and adding a dispersion at the end of a spec
leaves the earlier ones' draws unchanged. The scenario is written as TOML and read back before it is
flown, so the TOML file the report writes re-flies it bit for bit.

`check_campaign` refuses a spec before any run starts: each dispersion at its extremes (a bound
outside the plant's valid range is refused even if no run would draw it), then every run's scenario,
with the project's scenario loader (errors name the key).
"""
from __future__ import annotations

import copy
import itertools
import math
import time
import tomllib
from dataclasses import dataclass

import numpy as np
from tomli_w import dumps

from fcs.law.config import ConfigError
from fcs.law.values import ScenarioError
from sim_bridge.tools.campaign.dispersions import DispersionError
from sim_bridge.tools.campaign.spec import CampaignSpec, SpecError
from sim_bridge.tools.scenario import scenario_from_dict


@dataclass(frozen=True)
class RunPlan:
    index: int
    seed: int
    values: dict        # column -> drawn value
    scenario: dict      # the scenario tables, exactly as its TOML reads back
    toml: str


def run_seed(campaign_seed: int, index: int) -> int:
    ss = np.random.SeedSequence(campaign_seed, spawn_key=(index,))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def _roundtrip(d: dict) -> tuple[dict, str]:
    text = dumps(d)
    return tomllib.loads(text), text


def _draws(spec: CampaignSpec, index: int) -> list[dict]:
    """Each dispersion's values for run `index`, in spec order."""
    seed = run_seed(spec.seed, index)
    return [disp.draw(np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(j,))))
            for j, disp in enumerate(spec.dispersions)]


def derive_run(spec: CampaignSpec, index: int) -> RunPlan:
    d = copy.deepcopy(spec.base)
    d["name"] = f"{spec.name}-run{index:06d}"
    values: dict = {}
    for disp, v in zip(spec.dispersions, _draws(spec, index)):
        disp.apply(d, v)
        values.update(v)
    scen, text = _roundtrip(d)
    return RunPlan(index, run_seed(spec.seed, index), values, scen, text)


def check_scenario(d: dict, what: str) -> None:
    try:
        scenario_from_dict(d)
    except (ScenarioError, ConfigError, ValueError) as exc:
        raise SpecError(f"{what}: {exc}") from exc


def _show(values: dict) -> str:
    if len(values) <= 2:
        return ", ".join(f"{k} = {v!r}" for k, v in values.items())
    return ", ".join(f"{k} = {v:.4g}" for k, v in values.items())


def _probe_groups(spec: CampaignSpec) -> list[tuple[int, ...]]:
    """Dispersions probed together: those that write the same key (a set and an add of one key) are
    probed over every combination of their extremes (at most 64), the others one at a time."""
    by_target: dict[tuple, list[int]] = {}
    for j, disp in enumerate(spec.dispersions):
        for tgt in disp.targets():
            by_target.setdefault(tgt, []).append(j)
    groups = {(j,) for j in range(len(spec.dispersions))}
    for members in by_target.values():
        if len(members) > 1 and math.prod(len(spec.dispersions[j].probes()) for j in members) <= 64:
            groups.add(tuple(members))
    return sorted(groups)


def check_campaign(spec: CampaignSpec, indices=None) -> dict:
    """Raise SpecError naming the key if any run of `spec` could not be flown; returns timing figures."""
    t0 = time.perf_counter()
    check_scenario(copy.deepcopy(spec.base), f"base scenario {spec.base_ref!r}")
    context = _draws(spec, 0)   # the other dispersions as run 0 draws them (an `add` may need a `set` before it)
    for group in _probe_groups(spec):
        for combo in itertools.product(*[spec.dispersions[j].probes() for j in group]):
            probe = dict(zip(group, combo))
            d = copy.deepcopy(spec.base)
            try:
                for k, other in enumerate(spec.dispersions):
                    other.apply(d, probe.get(k, context[k]))
                scen, _ = _roundtrip(d)
            except DispersionError as exc:
                raise SpecError(str(exc)) from exc
            check_scenario(scen, " and ".join(f"{spec.dispersions[j].label} at {_show(probe[j])}" for j in group))
    n = 0
    for i in (range(spec.runs) if indices is None else indices):
        try:
            plan = derive_run(spec, i)
        except DispersionError as exc:
            raise SpecError(f"run {i}: {exc}") from exc
        check_scenario(plan.scenario, f"run {i} ({', '.join(f'{k} = {v!r}' for k, v in plan.values.items())})")
        n += 1
    return {"runs_checked": n, "check_s": round(time.perf_counter() - t0, 3)}
