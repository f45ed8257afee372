"""A process's first control cycle and first plant step take no path the later ones do not pay for at start-up.

In a real-time run the first law cycle took 12-35 ms: numba's typing of an ndarray argument asks numpy for
`np.ma.MaskedArray`, and numpy 2 imports numpy.ma only then. The first cycle slipped 10-100 ticks, and the
flight computer entered safe mode and re-seeded its observer at the start of every flight. So: after what
a process does before its loop (the kernels' load, fcs.law.warm_up), the first cycles import nothing, and the
warm-up leaves the flight's own flight computer exactly as built.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from fcs.law.flight_computer import make_flight_computer
from fcs.law.mission import load_mission
from fcs.law.warm_up import trim_sample, warm_up_law
from sim_bridge.plant.scenario import scenario_path

FCS_FIRST_CYCLES = r"""
import json, sys
from fcs.law.mission import load_mission
from fcs.law.warm_up import prepare_law, trim_sample
from fcs.law.flight_computer import make_flight_computer
m = load_mission(sys.argv[1])
prepare_law(m.fcs, m.schedule)                  # what fcs.app.main does before its loop
fc = make_flight_computer(m.fcs, m.schedule)
before = set(sys.modules)
for k in range(25):
    s = trim_sample(m.fcs, m.schedule, k)
    fc.step(s, k)
    fc.estimator_task(k)
print(json.dumps(sorted(set(sys.modules) - before)))
"""

PLANT_FIRST_STEPS = r"""
import json, sys
from fcs.law.records import ActuatorCommand, SensorSample
from sim_bridge.plant.kernels.kset import PLANT
from sim_bridge.plant.plant_sim import make_plant
from sim_bridge.plant.scenario import load_plant_scenario
sc = load_plant_scenario(sys.argv[1])
PLANT.load_for_process()                        # what sim_bridge.app.main does before its loop
plant = make_plant(sc)
s, cmd = SensorSample(), ActuatorCommand()
before = set(sys.modules)
for k in range(25):
    plant.sample(s)
    cmd.elevator_rad, cmd.throttle = s.elevator_applied_rad, s.throttle_applied
    plant.apply(cmd)
    plant.advance()
print(json.dumps(sorted(set(sys.modules) - before)))
"""


def _new_modules(script: str, *args: str) -> list:
    out = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.process
def test_the_first_cycles_import_nothing_in_a_fresh_process():
    for name in ("fig6", "real-step"):   # the SMO with ideal sensors; the UKF with the realistic airframe
        assert _new_modules(FCS_FIRST_CYCLES, str(scenario_path(name))) == [], name
        assert _new_modules(PLANT_FIRST_STEPS, name) == [], name


def test_the_warm_up_leaves_the_flights_flight_computer_as_built():
    m = load_mission(scenario_path("real-step"))
    cold = make_flight_computer(m.fcs, m.schedule)
    assert warm_up_law(m.fcs, m.schedule) > 0.0
    warm = make_flight_computer(m.fcs, m.schedule)
    for k in range(60):
        s = trim_sample(m.fcs, m.schedule, k)
        s.h_ft += 5.0 * k                      # off trim, so that the law and the estimator move
        a, b = cold.step(s, k), warm.step(s, k)
        cold.estimator_task(k)
        warm.estimator_task(k)
        assert (a.elevator_rad, a.throttle) == (b.elevator_rad, b.throttle), k
    _assert_same(cold.state(), warm.state(), "state")


def _assert_same(a, b, where: str) -> None:
    """Nested dicts of floats and arrays: equal to the bit."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}.{k}")
    else:
        assert np.array_equal(np.asarray(a), np.asarray(b)), where
