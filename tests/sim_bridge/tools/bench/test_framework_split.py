"""The in-process split of `hsv bench` (sim_bridge.tools.bench.framework): every variant flies the whole
run and the parts add up to the framework. Figures only: nothing here judges a speed."""
from sim_bridge.tools import inprocess_loop
from sim_bridge.tools.bench.framework import VARIANTS, _flown, format_split, inprocess_split
from sim_bridge.tools.scenario import load_scenario


def test_the_split_adds_up_and_names_every_part():
    r = inprocess_split("fig2", seconds=0.2, rounds=1)
    p = r["parts_us"]
    assert set(p) == {"executive", "nodes", "wire", "recording"}
    assert abs(sum(p.values()) - r["framework_us"]) < 0.05
    assert abs(r["kernels_us"] + r["framework_us"] - r["step_us"]) < 0.05
    assert set(r["variants_us"]) == set(VARIANTS) and r["framework_alone_us"] > 0
    assert "framework" in format_split(r) and "target <= 5 us" in format_split(r)


def test_each_ablation_still_flies_every_step_and_restores_the_wire():
    sc = load_scenario("fig2", duration_s=0.1)
    saved = inprocess_loop.quantise_sensor, inprocess_loop.quantise_command
    for v in VARIANTS:
        assert _flown(sc, v) > 0.0
    assert (inprocess_loop.quantise_sensor, inprocess_loop.quantise_command) == saved
