"""A starved flight computer (issue 14's watchdog under CPU load): many short stalls, each one a safe-mode
episode, must not take the controller's authority away.

In process and deterministic (sim_bridge.tools.inprocess_loop.run_inprocess with cycles left out): from
t = 1 s, every 60 ms the flight computer misses 25 control cycles (what the stall watchdog turns into
safe mode on a loaded machine: the commands are held), then resumes. With the fade-in restarting from
zero at each exit (the first version of the watchdog's recovery) fig2 diverged within 5 s (|q| > 2
rad/s); the fade now resumes by the gap's share of the transfer time. Required: no divergence, alpha
within 1 deg of the undisturbed in-process run's range, |dE| <= 5 deg, at least 2/3 of its climb; and
a full-length fade after a long gap (0.6 s) is still a full fade.
"""
from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.tools.inprocess_loop import run_inprocess

pytestmark = pytest.mark.slow
PERIOD, GAP = 60, 25  # steps


def _stalls(period: int, gap: int):
    def skip(k: int, fc) -> bool:
        phase = k % period
        if k <= 1000 or phase >= gap:
            return False
        if phase == 0:
            fc.enter_safe_mode()  # as the node's stall watchdog does
        return True
    return skip


def test_repeated_short_stalls_do_not_keep_the_controller_from_flying(paper_run):
    sc, clean = paper_run("fig2")
    r = run_inprocess(sc, skip_cycle=_stalls(PERIOD, GAP))
    h, c = r.history, clean.history
    alpha, alpha_c = np.degrees(h["alpha_rad"]), np.degrees(c["alpha_rad"])
    climb, climb_c = h["h_ft"][-1] - h["h_ft"][0], c["h_ft"][-1] - c["h_ft"][0]
    dE = float(np.degrees(np.nanmax(np.abs(h["elevator_rad"]))))
    print(f"{PERIOD}-step period, {GAP}-step stalls: diverged {r.divergence_reason!r}; alpha {alpha.min():.2f}.."
          f"{alpha.max():.2f} deg (clean {alpha_c.min():.2f}..{alpha_c.max():.2f}); |dE| max {dE:.2f} deg; "
          f"climb {climb:.0f} ft (clean {climb_c:.0f})")
    assert not r.diverged and r.steps_run == clean.steps_run
    assert alpha_c.min() - 1.0 <= alpha.min() and alpha.max() <= alpha_c.max() + 1.0
    assert dE <= 5.0
    # the reference filters lose the stalled time (gaps beyond MAX_CATCH_UP are not caught up): 42 % of
    # the cycles are missing, so the climb lags, but it is flown
    assert climb >= 2 / 3 * climb_c


def test_a_long_gap_still_fades_in_from_the_held_command():
    from fcs.law.config import load_config
    from fcs.law.control.commands import CommandSchedule
    from fcs.law.flight_computer import FlightComputer
    from hostile import trim_sample
    f = FlightComputer(load_config({"estimator": "truth"}), CommandSchedule(altitude_steps=((0.0, 2000.0),)))
    for k in range(100):
        f.step(trim_sample(k), k)
    f.enter_safe_mode()
    f.leave_safe_mode(trim_sample(700))   # 0.6 s later: more than the 0.5 s transfer time
    assert f._fade_w == 0.0
    f.step(trim_sample(700), 700)
    f.enter_safe_mode()
    f.leave_safe_mode(trim_sample(725))   # 25 ms later, the fade still in progress: not set back further
    assert 0.0 < f._fade_w <= 0.01
