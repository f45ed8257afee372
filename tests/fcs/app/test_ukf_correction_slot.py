"""The UKF's 50 Hz correction in its own slot of the flight computer's task table (issue 18).

The real node (fcs.app.node.FcsNode) of real-step (UKF) with its own task table on a fake clock: the
correction runs only in the estimator task, at offset 5 of every 20 ticks, never while the control
task runs, once per interval; and the compiled correction (fcs.law.kernels.ukf_correct) allocates
nothing, control cycles and corrections together (tracemalloc over 100 corrections).
"""
import tracemalloc
from dataclasses import replace

import pytest

from fcs.app.node import FcsNode
from fcs.law.flight_computer import make_flight_computer
from fcs.law.mission import load_mission
from fcs.law.records import VALID_SMO
from fcs.runtime.executive.clock import FakeClock
from hostile import trim_sample
from kernel_modes import with_kernels
from sim_bridge.plant.scenario import scenario_path


class _Link:
    """What the control task reads and writes of the MAVLink edge: the newest sample, the command out."""

    def __init__(self):
        self.sample, self.have_new = trim_sample(0), False

    def send_command(self, cmd):
        return True


def _sample(tick):
    s = trim_sample(tick)
    s.valid = VALID_SMO
    s.h_ft += 0.02 * tick            # a climb: residuals for the filter to correct
    return s


@pytest.mark.parametrize("kernels", ["compiled", "reference"])
def test_the_correction_runs_in_its_own_slot_never_inside_the_control_task(kernels):
    mission = load_mission(scenario_path("real-step"), 1.0)
    mission = replace(mission, fcs=replace(mission.fcs, kernels=kernels))
    link = _Link()
    node = FcsNode(mission, link, FakeClock())
    assert node.fc.kernels == kernels
    row = next(t for t in node.tasks if t.name == "estimator")
    assert (row.rate_hz, row.offset) == (50.0, 5)
    inside, corrected = {"control": False}, []
    est, step = node.fc.estimator, node.fc.step
    correct = est.correct

    def control_step(s, tick):
        inside["control"] = True
        try:
            return step(s, tick)
        finally:
            inside["control"] = False

    def guarded_correct(tick):
        assert not inside["control"], "the UKF correction ran inside the control task"
        corrected.append(tick)
        return correct(tick)

    node.fc.step, est.correct = control_step, guarded_correct
    for tick in range(1000):
        link.sample, link.have_new = _sample(tick), True
        node.cycle(tick)
    assert corrected and all(t % 20 == 5 for t in corrected)
    assert len(corrected) == 49                  # every 20 ticks once a full interval has been propagated
    assert est.corrections == 49 and est.covariance_resets == 0


@pytest.mark.slow   # 2,000 cycles under tracemalloc (a few seconds)
def test_the_compiled_correction_allocates_nothing():
    sc = with_kernels("real-step", duration_s=3.0)
    fc = make_flight_computer(sc.fcs, sc.schedule)
    assert fc.kernels == "compiled"
    samples = [_sample(k) for k in range(3000)]

    def fly(ticks):
        for k in ticks:
            fc.step(samples[k], k)
            if k % 20 == 5:
                fc.estimator_task(k)

    fly(range(0, 1000))                          # warm up: first-call allocations, numpy internals
    n0 = fc.estimator.corrections
    tracemalloc.start(1)
    try:
        before = tracemalloc.take_snapshot()
        fly(range(1000, 3000))
        after = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    flt = [tracemalloc.Filter(False, tracemalloc.__file__)]
    diff = after.filter_traces(flt).compare_to(before.filter_traces(flt), "lineno")
    blocks = sum(d.count_diff for d in diff)
    growth = sum(d.size_diff for d in diff)
    assert fc.estimator.corrections - n0 == 100
    # one allocation a correction (or a cycle) would be 100 (2,000) blocks; what stays is the last
    # value of the counters
    assert blocks < 20 and growth < 4096, diff[:5]
