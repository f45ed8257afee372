"""`hsv compare-observers` (sim_bridge.tools.compare.campaign): a short full matrix through the CLI, its files and
table, the UKF tuning taken from the sensor datasheet, and refused input."""
import json
import math

import pytest

from sim_bridge.tools.cli.main import main as hsv_main
from sim_bridge.tools.compare.campaign import PLANTS, SCENARIOS, jobs
from fcs.law.estimation.ukf_tuning import ukf_tuning
from sim_bridge.tools.compare.run import ROWS, build_scenario
from sim_bridge.plant.sensors import REALISTIC

pytestmark = [pytest.mark.process, pytest.mark.slow]   # an embedded Dask cluster: worker processes (about 20 s)

DURATION_S = 6.0   # > 5 s, so the estimate errors (t >= 5 s) exist


@pytest.fixture(scope="module")
def compare_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    rc = hsv_main(["compare-observers", "--duration", str(DURATION_S), "--out", str(out), "--workers", "2"])
    assert rc == 0
    return out


def test_every_scenario_plant_and_estimator_is_run_and_tabulated(compare_dir):
    summary = json.loads((compare_dir / "compare.json").read_text())
    rows = summary["rows"]
    assert summary["runs"] == len(rows) == len(SCENARIOS) * len(PLANTS) * len(ROWS)
    seen = {(r["scenario"], r["plant_preset"], r["row"]) for r in rows}
    assert seen == {(s, p, r) for s in SCENARIOS for p in PLANTS for r in ROWS}
    for r in rows:
        assert r["diverged"] is False, r
        assert r["duration_s"] == pytest.approx(DURATION_S)
        for key in ("gamma_rmse_deg", "alpha_rmse_deg", "gamma_max_err_deg", "alpha_max_err_deg"):
            assert r[key] is not None and math.isfinite(r[key]) and r[key] >= 0
        assert r["estimator_loop"]["calls"] == int(DURATION_S * 1000)
        assert 0 < r["estimator_loop"]["median_us"] <= r["estimator_loop"]["p99_us"]
        if r["row"].startswith("ukf"):
            # one correction per 20 ms task tick, the first once a full interval has been propagated
            assert r["estimator_correct"]["calls"] == int(DURATION_S * 50) - 1
            assert r["ukf_covariance_resets"] == 0
            assert r["ukf_nees_gamma_alpha_mean"] is not None
        else:
            assert r["estimator_correct"] is None
    by = {(r["scenario"], r["plant_preset"], r["row"]): r for r in rows}
    # truth measures gamma and alpha; the NN observer's alpha^ stays about 1.5 deg off (ERRATA E16)
    assert by[("fig6", "nominal", "truth")]["alpha_rmse_deg"] < 1e-5     # float32 wire only
    assert by[("fig6", "paper-corner", "smo-nn")]["alpha_rmse_deg"] > 1.0
    assert by[("fig6", "paper-corner", "ukf")]["alpha_rmse_deg"] < 0.1
    assert by[("fig6", "paper-corner", "ukf+ins")]["sensor_suite"] == "air-data+ins"


def test_markdown_table_and_plots_are_written(compare_dir):
    md = (compare_dir / "compare.md").read_text()
    lines = [ln for ln in md.splitlines() if ln.startswith("| fig")]
    assert len(lines) == len(SCENARIOS) * len(PLANTS) * len(ROWS)
    assert "alpha RMSE [deg]" in md and "UKF correct med/p99 [us]" in md
    for s in SCENARIOS:
        for p in PLANTS:
            png = compare_dir / f"compare-{s}-{p}.png"
            data = png.read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_ukf_is_tuned_from_the_sensor_datasheet():
    # The tuning is derived inside the law from the flight computer's datasheet (fcs.law.estimation.ukf_tuning);
    # the realistic sensor preset of a comparison run brings the matching datasheet (fcs.law.mission).
    sc = build_scenario("fig6", "nominal", "ukf", "realistic", 1.0)
    o = ukf_tuning(sc.fcs)
    assert o.sigma_h_ft == pytest.approx(math.sqrt(2.0 ** 2 + 0.1 ** 2 / 12))
    assert o.delay_h_s == pytest.approx(0.020) and o.delay_theta_s == pytest.approx(0.005)
    assert o.bias_theta_sigma_rad == pytest.approx(REALISTIC.theta_rad.bias)
    assert o.sigma_q_radps == pytest.approx(math.sqrt(REALISTIC.q_radps.noise_sigma ** 2 + 1e-4 ** 2 / 12))
    assert sc.sensor_preset == "realistic" and sc.sensor_suite == "air-data"
    ideal = build_scenario("fig6", "nominal", "ukf", "ideal", 1.0)
    assert ukf_tuning(ideal.fcs).sigma_h_ft == 0.01     # the defaults (ideal sensors)


def test_bad_input_is_refused_with_a_clear_error(tmp_path, capsys):
    assert hsv_main(["compare-observers", "--duration", "-1", "--out", str(tmp_path)]) == 2
    assert "--duration must be positive" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        hsv_main(["compare-observers", "--sensors", "perfect"])
    assert exc.value.code == 2
    with pytest.raises(ValueError, match="unknown comparison row"):
        jobs("ideal", 1.0, 1, rows=["kalman"])
