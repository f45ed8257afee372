"""Guidance option beside eq (24) (issue 11, item 4): law "feedforward" puts the filtered demand's rate
in the flight-path demand, gamma_d = asin((h_d' - k_hf (h - h_d)) / V). On fig2 (nominal plant, full
state, ideal sensors and actuators) it removes most of the paper's lag behind the command filter."""
import math

import numpy as np
import pytest

from fcs.law.control.flight_path import flight_path_demand, flight_path_demand_feedforward
from sim_bridge.tools.metrics import compute_metrics
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario


def half_step_delay_s(h: dict, h0: float = 110000.0, size: float = 2000.0) -> float:
    """Time between the filtered demand and the altitude passing half the step [s]."""
    t = h["t_s"]
    t_d = t[np.argmax(h["h_filt_ft"] - h0 >= size / 2)]
    t_h = t[np.argmax(h["h_ft"] - h0 >= size / 2)]
    return float(t_h - t_d)


def test_feedforward_demand_and_its_rate():
    # on the demand, climbing with it: gamma_d is the demand's own flight path and does not change
    gd, gd_dot = flight_path_demand_feedforward(110000.0, 110000.0, 15060.0, math.asin(0.01), 150.6, 0.0, 0.15)
    assert gd == pytest.approx(math.asin(0.01)) and gd_dot == pytest.approx(0.0, abs=1e-12)
    # with no demand rate it is eq (24)
    assert flight_path_demand_feedforward(110010.0, 110000.0, 15060.0, 0.001, 0.0, 0.0, 0.15) == \
        pytest.approx(flight_path_demand(110010.0, 110000.0, 15060.0, 0.001, 0.0, 0.15))
    # the rate is d/dt of the argument: (h_d'' - k (V sin(gamma) - h_d')) / V / sqrt(1 - arg^2)
    h, hd, V, g, hdd, hddd, k = 110020.0, 110000.0, 15060.0, 0.002, 90.0, 4.0, 0.15
    eps = 1e-4
    a0 = flight_path_demand_feedforward(h, hd, V, g, hdd, hddd, k)[0]
    a1 = flight_path_demand_feedforward(h + eps * V * math.sin(g), hd + eps * hdd, V, g, hdd + eps * hddd, hddd, k)[0]
    assert flight_path_demand_feedforward(h, hd, V, g, hdd, hddd, k)[1] == pytest.approx((a1 - a0) / eps, rel=1e-4)


@pytest.mark.slow
def test_feedforward_removes_the_lag_of_eq_24_on_fig2():
    out = {}
    for law in ("paper", "feedforward"):
        sc = load_scenario("fig2", fcs={"guidance": {"law": law}})
        r = run_inprocess(sc)
        m = compute_metrics(r.history, sc, "inprocess", r.diverged)
        out[law] = (m["altitude_settling_time_s"], m["altitude_max_deviation_ft"], half_step_delay_s(r.history),
                    m["altitude_overshoot_ft"], m["elevator_max_abs_deg"])
    print("settling [s], max lag [ft], half-step delay [s], overshoot [ft], max |dE| [deg]:", out)
    paper, ff = out["paper"], out["feedforward"]
    assert paper[0] == pytest.approx(34.9, abs=0.2) and paper[1] == pytest.approx(933, abs=5)   # README fig2
    assert ff[0] < 20.0 and ff[1] < 200.0 and ff[2] < 0.3 * paper[2] and ff[3] <= 40.0
