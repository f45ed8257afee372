"""Real time with an observer in the loop (issue 11): fig6 (NN-form SMO, 2000 ft step) and fig7 (100 ft/s
step) flown by the two processes on the ticker, telemetry on, through a link that loses 5 % of the
datagrams, meet the acceptance figures of their in-process runs (tests/sim_bridge/tools/test_paper_figures.py).

This is what the fcs's time base is for: the control task runs on every tick with the newest sample
it has (a lost or late sample gives a cycle on the previous one, predicted to the cycle's time), so the
observer and the DSC's filters keep the vehicle's time. The runs are shortened to what the figures need
(fig6: settling within 45 s, so 50 s; fig7: 12 s, so 20 s). The lost samples are counted, so the test
also checks the cycles really ran on stale data."""
import json

import pytest

from hsv_harness import RT_SCHED, hsv, load


def _fly(tmp_path, scenario: str, seconds: float, faults: str | None) -> tuple[dict, dict]:
    args = ["run", "--scenario", scenario, "--mode", "realtime", "--duration", str(seconds),
            "--out", str(tmp_path), "--no-plots", *RT_SCHED]
    if faults:
        args += ["--faults", faults]
    hsv(*args, timeout=seconds * 4 + 120)
    m, _ = load(tmp_path)
    fcs = json.loads((tmp_path / "fcs_summary.json").read_text())
    print(scenario, faults, {k: m.get(k) for k in ("altitude_settling_time_s", "speed_settling_time_s",
                                                  "gamma_est_rmse_deg", "late_commands", "missing_at_deadline",
                                                  "elevator_max_abs_deg")},
          {k: fcs.get(k) for k in ("law_cycles", "stale_cycles", "late_samples", "achieved_rate_hz")})
    return m, fcs


@pytest.mark.process
@pytest.mark.slow
@pytest.mark.acceptance   # 50 s of real time; fig7 below is make test's real-time observer run
def test_fig6_in_real_time_through_a_lossy_link_meets_its_in_process_figures(tmp_path):
    m, fcs = _fly(tmp_path, "fig6", 50.0, "loss=0.05,seed=4")
    assert not m["diverged"]
    assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= 45.0
    assert m["gamma_est_rmse_deg"] <= 0.01
    # about 5 % of the samples lost: those cycles ran on the previous sample
    assert fcs["stale_cycles"] > 0.02 * 50000


@pytest.mark.process
def test_fig7_in_real_time_through_a_lossy_link_meets_its_in_process_figures(tmp_path):
    m, fcs = _fly(tmp_path, "fig7", 20.0, "loss=0.05,seed=5")
    assert not m["diverged"]
    assert m["speed_settling_time_s"] is not None and m["speed_settling_time_s"] <= 12.0
    assert m["altitude_max_deviation_ft"] <= 50.0
    assert m["gamma_est_rmse_deg"] <= 0.01
    assert fcs["stale_cycles"] > 0.02 * 20000
