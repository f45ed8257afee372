"""The README's table of figures 2-7 ("Reproducing figures 2-7"), to the digits it shows, with both kernels.

The compiled law evaluates the RBF networks as products of per-dimension Gaussians (fcs.law.kernels.rbf)
and agrees with the reference to rounding, not to the bit; a paper figure must not move for it. Each
row is the README's, with the number of decimals printed there; `diverged` and the estimator columns
too. The runs are the session's (conftest.paper_run, 60 s in process).
"""
import math

import pytest

from sim_bridge.tools.metrics import compute_metrics

# README columns: metric key, decimals shown
COLUMNS = {"h_settling": ("altitude_settling_time_s", 1), "h_overshoot": ("altitude_overshoot_ft", 1),
           "h_final": ("altitude_final_error_ft", 1), "h_max_dev": ("altitude_max_deviation_ft", 0),
           "V_settling": ("speed_settling_time_s", 1), "V_max_dev": ("speed_max_deviation_fps", 2),
           "dE_max": ("elevator_max_abs_deg", 2), "thr_min": ("throttle_min", 3), "thr_max": ("throttle_max", 3),
           "gamma_rmse": ("gamma_est_rmse_deg", 5), "alpha_rmse": ("alpha_est_rmse_deg", 3)}
# the README's rows (None: "-" in the table, a column that does not apply: not compared)
README = {
    "fig2": dict(h_settling=34.9, h_overshoot=0.0, h_final=-9.5, h_max_dev=933, V_settling=None, V_max_dev=0.11,
                 dE_max=1.17, thr_min=0.159, thr_max=0.402, gamma_rmse=None, alpha_rmse=None),
    "fig3": dict(h_settling=None, h_overshoot=None, h_final=-8.6, h_max_dev=8.6, V_settling=7.5, V_max_dev=1.83,
                 dE_max=0.62, thr_min=0.174, thr_max=2.000, gamma_rmse=None, alpha_rmse=None),
    "fig4": dict(h_settling=34.6, h_overshoot=0.0, h_final=-7.9, h_max_dev=932, V_settling=None, V_max_dev=0.07,
                 dE_max=0.85, thr_min=0.156, thr_max=0.314, gamma_rmse=None, alpha_rmse=None),
    "fig5": dict(h_settling=None, h_overshoot=None, h_final=-7.1, h_max_dev=7.1, V_settling=7.5, V_max_dev=0.57,
                 dE_max=0.85, thr_min=0.166, thr_max=0.988, gamma_rmse=None, alpha_rmse=None),
    "fig6": dict(h_settling=33.2, h_overshoot=0.0, h_final=-0.6, h_max_dev=921, V_settling=None, V_max_dev=0.18,
                 dE_max=4.21, thr_min=0.156, thr_max=0.309, gamma_rmse=0.00001, alpha_rmse=1.500),
    "fig7": dict(h_settling=None, h_overshoot=None, h_final=0.3, h_max_dev=30.2, V_settling=7.5, V_max_dev=0.57,
                 dE_max=4.21, thr_min=0.165, thr_max=0.985, gamma_rmse=0.00000, alpha_rmse=1.500),
}
DECIMALS_OF_DEV = {"fig3": 1, "fig5": 1, "fig7": 1}   # "h max dev" shows one decimal in these rows


def _shown(value, decimals):
    return None if value is None else round(value, decimals) + 0.0   # -0.0 prints as 0.0


@pytest.mark.slow
@pytest.mark.parametrize("kernels", ["compiled", "reference"])
@pytest.mark.parametrize("name", sorted(README))
def test_the_readme_table_of_figures_2_to_7_holds_with_both_kernels(paper_run, name, kernels):
    sc, r = paper_run(name, None, kernels)
    assert sc.fcs.kernels == kernels and sc.plant_kernels == kernels
    assert not r.diverged
    m = compute_metrics(r.history, sc, "inprocess", r.diverged, r.divergence_reason)
    got, want = {}, {}
    for col, (key, dec) in COLUMNS.items():
        if README[name][col] is None:
            continue
        if col == "h_max_dev":
            dec = DECIMALS_OF_DEV.get(name, dec)
        v = m.get(key)
        got[col] = None if v is None or (isinstance(v, float) and math.isnan(v)) else _shown(v, dec)
        want[col] = _shown(README[name][col], dec)
    print(name, kernels, got)
    assert got == want
