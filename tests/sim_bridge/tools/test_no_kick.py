"""No elevator kick after a stall or a safe-mode re-seed (issue 18), in process and deterministic.

The flight computer misses 2-5 ms of cycles about every 0.15-0.4 s (seeded), and resumes either as after
a stall (the cycles caught up) or, in the re-seed runs, out of safe mode (fcs.law.flight_computer
leave_safe_mode), as the fcs process does after its watchdog. The kick is the elevator's excursion in
the 50 ms after an event beyond the undisturbed run's in the same window. Before the fix (the DSC
filters (38), (42) restarted at z = x_bar, z' = 0; a short re-seed left the law behind the vehicle) a
2-5 ms re-seed kicked fig2 by 3.7 deg, fig6 by 1.4 and real-step by 1.8; now every excess is under
0.3 deg (0.0, 0.23, 0.18 measured). A 25 ms re-seed (the process's safe mode: its sensor timeout is 20 ms)
kicked fig2 by 3.5 deg and real-step by 3.0; now 0.6 and 0.5. (fig6's SMO is still 2.8 deg: its gamma^,
alpha^ are 25 ms old when it is re-seeded, a limitation of the observer noted in docs/timing.md.)
"""
from __future__ import annotations

import numpy as np
import pytest

from cold_restart import cold_restart_elevator_deg, takeover_figures
from sim_bridge.tools.closed_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario

pytestmark = pytest.mark.slow
SECONDS = 12.0
WINDOW = 50        # steps after the event's end


def _events(n_steps: int, seed: int = 1, gaps=(2, 6)) -> dict[int, int]:
    rng = np.random.default_rng(seed)
    out, t = {}, 1000
    while t < n_steps - 200:
        out[t] = int(rng.integers(*gaps))
        t += int(rng.integers(150, 400))
    return out


def _skipper(events: dict[int, int], reseed: bool):
    def skip(k: int, fc) -> bool:
        for start, gap in events.items():
            if start <= k < start + gap:
                if k == start and reseed:
                    fc.enter_safe_mode()     # as the node's watchdog does; the next sample leaves it
                return True
        return False
    return skip


def _kicks(run, clean, events):
    dE, dc = np.degrees(run.history["elevator_rad"]), np.degrees(clean.history["elevator_rad"])
    excess = []
    for start, gap in events.items():
        w = slice(start, start + gap + WINDOW)
        excess.append(np.nanmax(np.abs(dE[w] - dE[start - 1])) - np.nanmax(np.abs(dc[w] - dc[start - 1])))
    return np.array(excess), float(np.nanmax(np.abs(dE))), float(np.nanmax(np.abs(dc)))


@pytest.fixture(scope="module")
def clean_runs():
    cache = {}

    def get(name):
        if name not in cache:
            sc = load_scenario(name, duration_s=SECONDS)
            cache[name] = (sc, run_inprocess(sc))
        return cache[name]
    return get


@pytest.mark.parametrize("name", ["fig2", "fig6", "real-step"])
@pytest.mark.parametrize("reseed", [False, True], ids=["stalls", "re-seeds"])
def test_short_stalls_and_re_seeds_do_not_kick_the_elevator(clean_runs, name, reseed):
    sc, clean = clean_runs(name)
    events = _events(sc.n_steps)
    r = run_inprocess(sc, skip_cycle=_skipper(events, reseed))
    excess, peak, peak_clean = _kicks(r, clean, events)
    print(f"{name} {'re-seeds' if reseed else 'stalls'}: {len(events)} events of 2-5 ms; worst kick "
          f"{excess.max():.3f} deg beyond the undisturbed run; max |dE| {peak:.2f} deg (undisturbed {peak_clean:.2f})")
    assert not r.diverged and r.steps_run == clean.steps_run
    assert len(events) >= 30
    assert excess.max() <= 0.3
    assert peak <= peak_clean + 0.3


@pytest.mark.parametrize("name,bound_deg", [("fig2", 1.0), ("real-step", 1.0), ("fig6", 3.5)])
def test_a_re_seed_after_the_processs_sensor_timeout_does_not_kick_the_elevator(clean_runs, name, bound_deg):
    """25 ms out of safe mode (beyond the 20-cycle catch-up: the observer is re-seeded, the DSC filters
    re-anchored), three times."""
    sc, clean = clean_runs(name)
    events = {3000: 25, 6000: 25, 9000: 25}
    r = run_inprocess(sc, skip_cycle=_skipper(events, True))
    excess, peak, _ = _kicks(r, clean, events)
    print(f"{name}: 25 ms re-seeds, kicks {np.round(excess, 3)} deg beyond the undisturbed run")
    assert not r.diverged
    assert excess.max() <= bound_deg


@pytest.mark.parametrize("silence_ms", [300, 1000, 2000])
def test_a_cold_restart_from_the_checkpoint_fades_in_without_a_jump(silence_ms):
    """`fcs --resume` in process (tests/support/cold_restart.py): killed 20 ms after its checkpoint of
    t = 19.5 s, commanding again after `silence_ms` of the plant's HOLD then TRIM. The commands fade in from
    the applied position: no jump between two commands (measured at most 0.05 deg). How far the elevator
    then moves is the law correcting the drift on trim (0.9-5.5 deg for 1-2 s), printed."""
    ck, kill = 19_500, 19_520
    elev = cold_restart_elevator_deg("fig2", ck, kill, kill + silence_ms)
    excursion, jump = takeover_figures(elev, kill + silence_ms)
    print(f"cold restart after {silence_ms} ms: excursion {excursion:.2f} deg, largest change between two "
          f"commands {jump:.3f} deg")
    assert np.all(np.isfinite(elev)) and len(elev) >= kill + silence_ms + 1000
    assert jump <= 0.1
