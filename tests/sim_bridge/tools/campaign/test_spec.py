"""Campaign specs without a cluster: key paths, dispersions, per-run derivation, criteria, statistics,
the results store's exactly-once rows, and bad specs refused (exit 2, the key named) before any run."""
import copy
import math
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from campaign_harness import write_spec
from sim_bridge.tools.campaign.criteria import CriterionError, parse_criterion
from sim_bridge.tools.campaign.derive import check_campaign, derive_run, run_seed
from sim_bridge.tools.campaign.dispersions import parse_dispersion
from sim_bridge.tools.campaign.keypath import KeyPathError, get_value, parse_key, set_value
from sim_bridge.tools.campaign.run_metrics import CORE_METRICS, KNOWN_METRICS, run_metrics
from sim_bridge.tools.campaign.spec import SpecError, load_spec, parse_spec
from sim_bridge.tools.campaign.stats import separation_score, spearman_score, top_two, wilson_interval
from sim_bridge.tools.campaign.store import ResultStore
from sim_bridge.plant.params import TABLE1_BOUNDS
from sim_bridge.tools.scenario import scenario_from_dict


def _spec(dispersions=(), criteria=(), runs=10, **campaign):
    raw = {"campaign": {"base": "fig6", "runs": runs, "seed": 3, **campaign}, "scenario": {"duration_s": 2.0},
           "dispersion": list(dispersions), "criterion": list(criteria)}
    return parse_spec(raw, "unit")


def test_key_paths_reach_tables_and_list_elements():
    assert parse_key("commands.altitude_steps[0][1]") == ("commands", "altitude_steps", 0, 1)
    d = {"commands": {"altitude_steps": [[0.0, 2000.0]]}}
    assert get_value(d, parse_key("commands.altitude_steps[0][1]")) == 2000.0
    set_value(d, parse_key("commands.altitude_steps[0][1]"), -500.0)
    set_value(d, parse_key("fcs.guidance.law"), "feedforward")        # missing tables are created
    assert d == {"commands": {"altitude_steps": [[0.0, -500.0]]}, "fcs": {"guidance": {"law": "feedforward"}}}
    with pytest.raises(KeyPathError, match=r"commands.speed_steps\[0\]"):
        set_value(d, parse_key("commands.speed_steps[0][1]"), 1.0)  # never creates list elements
    with pytest.raises(KeyPathError, match="cannot parse"):
        parse_key("plant..drho")


def test_every_run_derives_from_spec_seed_and_index_alone():
    spec = _spec([{"key": "plant.drho", "dist": "uniform", "low": -0.06, "high": 0.06},
                  {"key": "sensors.seed", "dist": "integer", "low": 0, "high": 9}])
    a = [derive_run(spec, i) for i in range(10)]
    b = [derive_run(spec, i) for i in reversed(range(10))][::-1]
    assert [p.toml for p in a] == [p.toml for p in b]
    assert len({p.values["plant.drho"] for p in a}) == 10
    assert a[3].seed == run_seed(3, 3) and a[3].seed != a[4].seed
    # a dispersion added at the end leaves the earlier draws as they were
    more = _spec([{"key": "plant.drho", "dist": "uniform", "low": -0.06, "high": 0.06},
                  {"key": "sensors.seed", "dist": "integer", "low": 0, "high": 9},
                  {"key": "initial.alpha_deg", "dist": "uniform", "low": 0.0, "high": 1.0}])
    assert [derive_run(more, i).values["plant.drho"] for i in range(10)] == [p.values["plant.drho"] for p in a]
    # the TOML reads back to exactly the scenario that is flown
    sc = scenario_from_dict(a[5].scenario)
    assert sc.plant.drho == a[5].values["plant.drho"] and sc.sensor_seed == a[5].values["sensors.seed"]
    assert sc.name == "unit-run000005"


def test_dispersion_kinds_draw_within_their_bounds():
    rng = np.random.default_rng(0)
    normal = parse_dispersion(0, {"key": "x", "dist": "normal", "mean": 1.0, "sigma": 2.0, "low": 0.0, "high": 1.5})
    xs = np.array([normal.draw(rng)["x"] for _ in range(4000)])
    assert xs.min() >= 0.0 and xs.max() <= 1.5 and 0.6 < xs.mean() < 0.9   # truncated N(1, 4) on [0, 1.5]
    integer = parse_dispersion(1, {"key": "s", "dist": "integer", "low": 3, "high": 5})
    assert {integer.draw(rng)["s"] for _ in range(200)} == {3, 4, 5}
    choice = parse_dispersion(2, {"key": "e", "dist": "choice", "values": ["a", "b"], "weights": [1, 0]})
    assert {choice.draw(rng)["e"] for _ in range(50)} == {"a"}
    for shape in ("uniform", "normal", "corners"):
        box = parse_dispersion(3, {"dist": "box_scale", "scale": 2.0, "shape": shape})
        draws = [box.draw(rng) for _ in range(300)]
        for k, b in TABLE1_BOUNDS.items():
            v = np.array([d[f"plant.{k}"] for d in draws])
            assert np.all(np.abs(v) <= 2.0 * b + 1e-15)
            if shape == "corners":
                assert set(np.round(np.abs(v) / b, 12)) == {2.0}
            else:
                assert v.min() < 0 < v.max()


def test_add_and_scale_act_on_the_base_value():
    spec = _spec([{"key": "initial.alpha_deg", "dist": "uniform", "low": 0.1, "high": 0.2, "op": "add"},
                  {"key": "commands.altitude_steps[0][1]", "dist": "choice", "values": [-1], "op": "scale"}])
    p = derive_run(spec, 0)
    assert p.scenario["initial"]["alpha_deg"] == 1.5 + p.values["initial.alpha_deg"]   # fig6: 1.5 deg
    assert p.scenario["commands"]["altitude_steps"] == [[0.0, -2000.0]]


def test_criteria_judge_and_rank_runs():
    c = parse_criterion(0, {"metric": "altitude_settling_time_s", "max": 45.0})
    assert c.passed({"altitude_settling_time_s": 40.0}) and not c.passed({"altitude_settling_time_s": 46.0})
    assert not c.passed({"altitude_settling_time_s": None})               # never settled
    assert c.badness({"altitude_settling_time_s": None}) == math.inf
    lenient = parse_criterion(1, {"metric": "gamma_est_rmse_deg", "max": 0.1, "missing": "pass", "name": "g"})
    assert lenient.passed({}) and lenient.column == "pass_g"
    d = parse_criterion(2, {"metric": "diverged", "equals": False})
    assert d.passed({"diverged": False}) and not d.passed({"diverged": True})
    a = parse_criterion(3, {"metric": "altitude_final_error_ft", "abs_max": 20.0})
    assert a.passed({"altitude_final_error_ft": -19.0}) and not a.passed({"altitude_final_error_ft": -21.0})


def test_known_metrics_cover_what_compute_metrics_returns():
    from sim_bridge.tools.inprocess_loop import run_inprocess
    from sim_bridge.tools.scenario import load_scenario
    seen = set()
    for name in ("fig2", "fig6"):
        sc = load_scenario(name, duration_s=6.0)
        r = run_inprocess(sc)
        m = run_metrics(r.history, sc, "inprocess", r.diverged, r.divergence_reason)
        assert set(m) <= set(KNOWN_METRICS), set(m) - set(KNOWN_METRICS)
        seen |= set(m)
    assert seen == set(KNOWN_METRICS)
    assert set(CORE_METRICS) < set(KNOWN_METRICS)


def test_wilson_interval_and_parameter_importance():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.27753, abs=1e-5)
    lo, hi = wilson_interval(5, 10)
    assert (lo, hi) == (pytest.approx(0.23659, abs=1e-5), pytest.approx(0.76341, abs=1e-5))
    lo, hi = wilson_interval(997, 1000)
    assert lo == pytest.approx(0.99118, abs=1e-4) and hi <= 1.0
    assert wilson_interval(0, 0) is None
    x = np.linspace(0, 1, 50)
    failed = x > 0.7
    assert separation_score(x, failed) == 1.0
    assert separation_score(np.random.default_rng(1).random(50), failed) < 0.5
    assert top_two({"a": 0.1, "b": 0.9, "c": 0.5}) == ["b", "c"]


def test_rank_statistics_match_values_worked_by_hand():
    # Ties take average ranks: x = 1, 2, 2, 3 -> ranks 1, 2.5, 2.5, 4; failed are the 2nd and 4th runs:
    # U = (2.5 + 4) - 2*3/2 = 3.5, AUC = 3.5 / (2*2) = 0.875, |2 AUC - 1| = 0.75.
    assert separation_score(np.array([1.0, 2.0, 2.0, 3.0]), np.array([False, True, False, True])) == 0.75
    assert separation_score(np.array([1.0, np.nan, 2.0]), np.array([True, True, False])) == 1.0  # NaN left out
    # Spearman: ranks of y = 1, 2, 4, 5, 3 against 1..5: rho = 1 - 6 * (0+0+1+1+4) / (5 * 24) = 0.7.
    x, y = np.arange(5.0), np.array([10.0, 20.0, 40.0, 50.0, 30.0])
    assert spearman_score(x, y) == pytest.approx(0.7, abs=1e-12)
    assert spearman_score(x, -y) == pytest.approx(0.7, abs=1e-12)       # the magnitude
    assert spearman_score(x, np.ones(5)) == 0.0 and spearman_score(x[:2], y[:2]) == 0.0


def test_results_store_keeps_one_row_a_run_across_duplicates_crashes_and_compactions(tmp_path):
    store = ResultStore(tmp_path, {"run": "int", "x": "number"})
    hist = {"t_s": np.arange(3, dtype=np.float32)}
    store.write({"run": 2, "x": 2.5}, hist)
    store.write({"run": 0, "x": None}, hist)
    store.write({"run": 2, "x": 2.5}, hist)                  # a retried task delivers run 2 again
    (store.parts / ".run-000009.parquet.1-0.tmp").write_bytes(b"PAR1 half a file")  # a writer killed mid-write
    assert store.done_indices() == {0, 2}
    assert store.compact() == 2
    store.write({"run": 1, "x": 1.5}, hist)
    store.write({"run": 2, "x": 2.5}, hist)
    assert store.done_indices() == {0, 1, 2}
    assert store.compact() == 3
    t = pq.read_table(tmp_path / "results.parquet")
    assert t.column("run").to_pylist() == [0, 1, 2] and t.column("x").to_pylist() == [None, 1.5, 2.5]
    assert pq.read_table(tmp_path / "histories.parquet").column("run").to_pylist() == [0, 1, 2]
    assert [p.name for p in store.parts.iterdir()] == [".run-000009.parquet.1-0.tmp"]


@pytest.mark.process
@pytest.mark.parametrize("edit, key", [
    (("[[dispersion]]\nkey = \"initial.alpha_deg\"", "[[dispersion]]\nkey = \"initial.alpha_deg\"\nsigmaa = 1"),
     "sigmaa"),
    (("[campaign]\n", "[campaign]\nrunz = 3\n"), "campaign.runz"),
    (("key = \"sensors.seed\"", "key = \"sensors.sead\""), "sensors.sead"),
    (("low = 10.0\nhigh = 120.0", "low = 120.0\nhigh = 10.0"), "bounds reversed"),
    (("dist = \"box_scale\"\nscale = 1.0", "dist = \"box_scale\"\nscale = 20.0"), "plant.drho = 1.2 is outside"),
    (("runs = 40", "runs = 0"), "campaign.runs"),
    (("metric = \"diverged\"", "metric = \"divergd\""), "unknown metric 'divergd'"),
    (("metric = \"elevator_max_abs_deg\"\nmax = 3.0", "metric = \"estimator\"\nmax = 3.0"),
     "max needs a numeric metric"),
    (("key = \"fcs.estimator\"", "key = \"fcs.guidance.flavour\""), "guidance.flavour"),
])
def test_bad_specs_are_refused_with_the_key_named_before_any_run(tmp_path, edit, key):
    spec = write_spec(tmp_path / "good.toml")
    text = spec.read_text()
    assert edit[0] in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(edit[0], edit[1], 1))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "campaign", str(bad), "--out", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert key in r.stderr and r.stderr.startswith("hsv: error: ")
    assert not out.exists()                                    # refused before a folder or a cluster existed


def test_a_plant_range_violation_is_found_at_the_bounds_even_if_no_run_draws_it():
    spec = _spec([{"key": "plant.drho", "dist": "uniform", "low": 0.0, "high": 1.0}], runs=1)
    assert derive_run(spec, 0).values["plant.drho"] < 1.0
    with pytest.raises(SpecError, match=r"plant.drho = 1.0 is outside \(-1, 1\)"):
        check_campaign(spec)


def test_a_combination_that_only_some_runs_hit_is_found_before_any_run():
    # estimator 'truth' needs sensors.suite 'full'; fig6 flies air-data: every run that draws truth is invalid
    spec = _spec([{"key": "fcs.estimator", "dist": "choice", "values": ["smo-nn", "truth"]}], runs=20)
    with pytest.raises(SpecError, match=r"(sensors.suite must be 'full'|fcs.estimator = 'truth')"):
        check_campaign(spec)


def test_a_set_then_add_on_one_key_is_checked_as_flown():
    spec = _spec([{"key": "plant.drho", "dist": "uniform", "low": -0.5, "high": 0.5},
                  {"key": "plant.drho", "name": "drho_extra", "dist": "uniform", "low": 0.0, "high": 0.6, "op": "add"}])
    p = derive_run(spec, 1)
    assert p.scenario["plant"]["drho"] == p.values["plant.drho"] + p.values["drho_extra"]
    with pytest.raises(SpecError, match=r"plant.drho = 1\.\d+ is outside"):
        check_campaign(spec)


def test_spec_file_paths_and_resume_copies_hash_the_same(tmp_path):
    spec = load_spec(write_spec(tmp_path / "s.toml"))
    again = parse_spec(copy.deepcopy(spec.raw), spec.name, None, base_raw=copy.deepcopy(spec.base_raw))
    assert again.digest == spec.digest
    assert [derive_run(again, i).toml for i in range(3)] == [derive_run(spec, i).toml for i in range(3)]
    base = tmp_path / "mybase.toml"
    base.write_text('name = "b"\nduration_s = 2.0\n[commands]\nspeed_steps = [[0.0, 50.0]]\n')
    (tmp_path / "rel.toml").write_text('[campaign]\nbase = "mybase.toml"\nruns = 2\n')
    rel = load_spec(tmp_path / "rel.toml")
    assert rel.base["commands"]["speed_steps"] == [[0.0, 50.0]]


def test_a_campaign_folder_is_not_reused_and_resume_refuses_another_spec(tmp_path):
    from sim_bridge.tools.campaign.orchestrate import open_new, open_resume
    spec_path = write_spec(tmp_path / "s.toml", runs=3)
    spec, folder = open_new(str(spec_path), str(tmp_path / "c"))
    assert (folder / "campaign.json").is_file() and (folder / "spec.toml").read_text() == spec_path.read_text()
    with pytest.raises(SpecError, match="already holds a campaign"):
        open_new(str(spec_path), str(folder))
    again, _ = open_resume(str(folder), None)                 # the folder's own copy of the spec
    assert again.digest == spec.digest
    assert open_resume(str(folder), str(spec_path))[0].digest == spec.digest
    other = write_spec(tmp_path / "other.toml", runs=4)
    with pytest.raises(SpecError, match="differs from the spec the campaign was started with"):
        open_resume(str(folder), str(other))
    with pytest.raises(SpecError, match="not a campaign folder"):
        open_resume(str(tmp_path), None)


def test_progress_counts_rate_and_eta(tmp_path):
    import io

    from sim_bridge.tools.campaign.progress import Progress
    out = io.StringIO()
    p = Progress("c", 10, 4, tmp_path / "progress.json", out, log_every_s=0.0)
    p.start()
    p.count(True, False)
    p.count(False, False)
    p.count(None, True)
    p.running, p.lost = 2, 1
    p.update(force=True)
    snap = p.snapshot()
    assert (snap["done"], snap["passed"], snap["failed"], snap["errors"], snap["lost"]) == (7, 1, 1, 1, 1)
    assert snap["runs_per_s"] > 0 and snap["eta_s"] == pytest.approx(3 / snap["runs_per_s"], abs=0.1)
    assert "7/10 done (pass 1, fail 1, error 1)  running 2  lost 1" in out.getvalue()
    assert (tmp_path / "progress.json").is_file()


def test_the_drag_bound_of_a_slow_down_is_its_step_over_the_idle_deceleration_at_the_runs_trim():
    from sim_bridge.plant.trim import idle_deceleration_fps2
    from sim_bridge.tools.metrics import speed_drag_bound_s
    from sim_bridge.tools.scenario import load_scenario
    slow = load_scenario("real-step", commands={"altitude_steps": [], "speed_steps": [[0.0, -100.0]]},
                         plant={"preset": "nominal", "dm": 0.05}, initial={"V_fps": 200.0})
    decel = idle_deceleration_fps2(slow.plant, 15_260.0, 110_000.0, 0.0)   # its own plant and initial speed
    assert speed_drag_bound_s(slow) == pytest.approx(100.0 / decel, rel=1e-12)
    assert 100.0 / 5.9 < speed_drag_bound_s(slow) < 100.0 / 3.8
    later = load_scenario("real-step", commands={"altitude_steps": [], "speed_steps": [[3.0, -60.0], [5.0, -40.0]]})
    assert speed_drag_bound_s(later) == pytest.approx(3.0 + 100.0 / idle_deceleration_fps2(later.plant), rel=1e-6)
    fast = load_scenario("real-step", commands={"altitude_steps": [], "speed_steps": [[0.0, 100.0]]})
    assert speed_drag_bound_s(fast) is None and speed_drag_bound_s(load_scenario("fig2")) is None


def test_a_criterion_with_a_per_run_limit_judges_only_the_runs_it_applies_to():
    c = parse_criterion(0, {"name": "slow", "metric": "speed_settling_time_s",
                            "max": {"metric": "speed_settling_drag_bound_s", "scale": 1.15, "offset": 2.0},
                            "when": {"metric": "speed_step_fps", "below": 0.0}})
    slow = {"speed_step_fps": -100.0, "speed_settling_drag_bound_s": 20.0}
    assert c.passed({**slow, "speed_settling_time_s": 25.0})                    # <= 1.15 x 20 + 2 = 25
    assert not c.passed({**slow, "speed_settling_time_s": 25.01})
    assert not c.passed({**slow, "speed_settling_time_s": None})                # never settled
    assert not c.passed({"speed_step_fps": -100.0, "speed_settling_time_s": 5.0})   # no bound: fails
    assert c.passed({"speed_step_fps": 100.0, "speed_settling_time_s": 30.0}) is None   # a speed-up: not judged
    assert c.badness({**slow, "speed_settling_time_s": 24.0}) == pytest.approx(-1.0)    # the margin ranks
    assert c.describe() == ("speed_settling_time_s <= 1.15 x speed_settling_drag_bound_s + 2 "
                            "when speed_step_fps < 0")
    for bad, key in (({"max": {"metric": "nope"}}, "metric"), ({"max": {"metric": "diverged"}}, "not a number"),
                     ({"max": {"metric": "speed_step_fps", "scale": "x"}}, "scale"),
                     ({"max": 1.0, "when": {"metric": "speed_step_fps"}}, "above and/or below"),
                     ({"max": 1.0, "when": {"metric": "speed_step_fps", "above": 1.0, "below": 0.0}}, "no run"),
                     ({"max": 1.0, "when": {"metric": "speed_step_fps", "over": 1.0}}, "unknown key"),
                     ({"abs_max": {"metric": "speed_step_fps"}}, "finite number")):
        with pytest.raises(CriterionError, match=key):
            parse_criterion(1, {"metric": "speed_settling_time_s", **bad})


def test_rows_and_report_count_a_when_criterion_over_its_own_runs(tmp_path):
    from sim_bridge.tools.campaign.report import build_report
    from sim_bridge.tools.campaign.rows import make_row
    spec = _spec(criteria=[{"metric": "diverged", "equals": False},
                           {"name": "up", "metric": "speed_settling_time_s", "max": 12.0,
                            "when": {"metric": "speed_step_fps", "above": 0.0}},
                           {"name": "down", "metric": "speed_settling_time_s",
                            "max": {"metric": "speed_settling_drag_bound_s", "scale": 1.15, "offset": 2.0},
                            "when": {"metric": "speed_step_fps", "below": 0.0}}], runs=4)
    metrics = [{"diverged": False, "speed_step_fps": 100.0, "speed_settling_time_s": 8.0},
               {"diverged": False, "speed_step_fps": 100.0, "speed_settling_time_s": 13.0},
               {"diverged": False, "speed_step_fps": -100.0, "speed_settling_time_s": 21.0,
                "speed_settling_drag_bound_s": 18.0},
               {"diverged": False, "speed_step_fps": -100.0, "speed_settling_time_s": 23.0,
                "speed_settling_drag_bound_s": 19.0}]
    rows = [make_row(spec, i, i, {}, {"metrics": m}) for i, m in enumerate(metrics)]
    assert [(r["pass_up"], r["pass_down"], r["pass"]) for r in rows] == [(True, None, True), (False, None, False),
                                                                         (None, True, True), (None, True, True)]
    rep = build_report(spec, tmp_path, rows, {}, {})
    by = {c["name"]: c for c in rep["criteria"]}
    assert (by["up"]["passed"], by["up"]["runs"]) == (1, 2) and (by["down"]["passed"], by["down"]["runs"]) == (2, 2)
    assert (by["down"]["limit_min"], by["down"]["limit_max"]) == (pytest.approx(22.7), pytest.approx(23.85))
    assert [w["run"] for w in rep["worst"]["down"]] == [3, 2] and rep["worst"]["down"][0]["limit"] == 23.85
    md = (tmp_path / "report.md").read_text()
    assert "when speed_step_fps < 0" in md and "limits 22.7 .. 23.85" in md
