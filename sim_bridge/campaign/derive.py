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
import time
import tomllib
from dataclasses import dataclass

import numpy as np

from fcs.config import ConfigError
from fcs.mission import MissionError
from sim_bridge.campaign.dispersions import DispersionError
from sim_bridge.campaign.spec import CampaignSpec, SpecError
from sim_bridge.scenario import scenario_from_dict
from sim_bridge.toml_write import dumps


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


def derive_run(spec: CampaignSpec, index: int) -> RunPlan:
    seed = run_seed(spec.seed, index)
    d = copy.deepcopy(spec.base)
    d["name"] = f"{spec.name}-run{index:06d}"
    values: dict = {}
    for j, disp in enumerate(spec.dispersions):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(j,)))
        v = disp.draw(rng)
        disp.apply(d, v)
        values.update(v)
    scen, text = _roundtrip(d)
    return RunPlan(index, seed, values, scen, text)


def check_scenario(d: dict, what: str) -> None:
    try:
        scenario_from_dict(d)
    except (MissionError, ConfigError, ValueError) as exc:
        raise SpecError(f"{what}: {exc}") from exc


def check_campaign(spec: CampaignSpec, indices=None) -> dict:
    """Raise SpecError naming the key if any run of `spec` could not be flown; returns timing figures."""
    t0 = time.perf_counter()
    check_scenario(copy.deepcopy(spec.base), f"base scenario {spec.base_ref!r}")
    for disp in spec.dispersions:
        for probe in disp.probes():
            d = copy.deepcopy(spec.base)
            try:
                disp.apply(d, probe)
                scen, _ = _roundtrip(d)
            except DispersionError as exc:
                raise SpecError(str(exc)) from exc
            shown = ", ".join(f"{k} = {v!r}" for k, v in probe.items()) if len(probe) <= 2 else \
                ", ".join(f"{k} = {v:.4g}" for k, v in probe.items())
            check_scenario(scen, f"{disp.label} at {shown}")
    n = 0
    for i in (range(spec.runs) if indices is None else indices):
        try:
            plan = derive_run(spec, i)
        except DispersionError as exc:
            raise SpecError(f"run {i}: {exc}") from exc
        check_scenario(plan.scenario, f"run {i} ({', '.join(f'{k} = {v!r}' for k, v in plan.values.items())})")
        n += 1
    return {"runs_checked": n, "check_s": round(time.perf_counter() - t0, 3)}
