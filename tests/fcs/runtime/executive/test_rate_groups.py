"""Rate groups of the executive: every slow task in a slot of its own, never inside the control task, and
never lost when its tick is skipped (it runs on the first tick at or after its due time). Fake clock."""
from __future__ import annotations

import pytest

from fcs.app.node import FCS_TASKS
from fcs.runtime.executive.clock import FakeClock
from fcs.runtime.executive.executive import Executive
from fcs.runtime.executive.schedule import TaskSpec, task_table, validate_schedule
from sim_bridge.app.node import PLANT_TASKS

ALL_FCS_FEATURES = {"estimator", "telemetry", "link", "checkpoint", "lane", "cross_channel"}
FCS_VALUES = {"estimator_rate_hz": 50.0, "telemetry_rate_hz": 100, "xch_rate_hz": 10.0,
              "control_budget_us": 300.0, "estimator_budget_us": 200.0}


def _recording(names, log):
    def make(name):
        def fn(tick, now_ns):
            log.append((name, tick))
        return fn
    return {n: make(n) for n in names}


@pytest.mark.parametrize("table,values,features", [
    (FCS_TASKS, FCS_VALUES, ALL_FCS_FEATURES),
    (PLANT_TASKS, {"telemetry_rate_hz": 100, "gcs_rate_hz": 10}, {"telemetry", "link", "ground"}),
])
def test_the_task_tables_fit_and_no_two_slow_tasks_share_a_tick(table, values, features):
    tasks = task_table(table, 1000, values, features)
    info = validate_schedule(1000, tasks)
    assert info.worst_load_us <= 1000.0
    slow = [(t, d) for t, d in zip(tasks, info.divisors) if d > 1]
    for tick in range(info.hyperperiod_ticks):
        on_tick = [t.name for t, d in slow if tick % d == t.offset]
        assert len(on_tick) <= 1, (tick, on_tick)


def test_a_slow_task_never_runs_inside_the_control_task():
    clock = FakeClock()
    log = []
    inside = {"control": False}
    names = [t.name for t in task_table(FCS_TASKS, 1000, FCS_VALUES, ALL_FCS_FEATURES)]
    calls = _recording(names, log)

    def control(tick, now_ns):
        inside["control"] = True
        clock.advance(50_000)
        log.append(("control", tick))
        inside["control"] = False

    def guarded(name):
        fn = calls[name]

        def run(tick, now_ns):
            assert not inside["control"], f"{name} ran inside the control task"
            fn(tick, now_ns)
        return run

    callbacks = {n: guarded(n) for n in names}
    callbacks["control"] = control
    ex = Executive(1000, task_table(FCS_TASKS, 1000, FCS_VALUES, ALL_FCS_FEATURES), callbacks, clock)
    for tick in range(2000):
        ex.run_cycle(tick)
    per_tick = {}
    for name, tick in log:
        per_tick.setdefault(tick, []).append(name)
    assert all(names_on[0] == "control" for names_on in per_tick.values())   # control first on every tick
    assert all(len(names_on) <= 2 for names_on in per_tick.values())         # and one slow task at most
    assert sum(1 for n, _ in log if n == "checkpoint") == 2 and ("checkpoint", 500) in log


def test_a_skipped_due_tick_runs_the_task_on_the_first_tick_after_it():
    clock = FakeClock()
    log = []
    tasks = [TaskSpec("control", 1000, 0, 300), TaskSpec("checkpoint", 1, 500, 600),
             TaskSpec("telemetry", 100, 9, 100)]
    ex = Executive(1000, tasks, _recording(["control", "checkpoint", "telemetry"], log), clock)
    for tick in list(range(0, 499)) + list(range(503, 1600)):   # ticks 499..502 skipped: 500 was due
        ex.run_cycle(tick)
    ck = [t for n, t in log if n == "checkpoint"]
    assert ck == [503, 1500]                 # the missed one on the first tick after, then on its grid
    tl = [t for n, t in log if n == "telemetry"]
    assert 503 in tl and 499 not in tl       # tick 499 was skipped: telemetry ran at 503, once
    assert tl.count(503) == 1 and 509 in tl
    assert ex.caught_up == 2 and ex.summary()["slow_tasks_caught_up"] == 2


def test_a_long_gap_runs_each_missed_task_once_in_table_order():
    clock = FakeClock()
    log = []
    tasks = [TaskSpec("control", 1000, 0, 300), TaskSpec("a", 1, 7, 100), TaskSpec("b", 10, 3, 100)]
    ex = Executive(1000, tasks, _recording(["control", "a", "b"], log), clock)
    ex.run_cycle(0)
    ex.run_cycle(5000)                       # 4999 ticks skipped: a was due 5 times, b 500 times
    assert log == [("control", 0), ("control", 5000), ("a", 5000), ("b", 5000)]
    ex.run_cycle(5001)
    ex.run_cycle(5002)
    ex.run_cycle(5003)
    assert log[-1] == ("b", 5003)            # back on its own grid


def test_consecutive_ticks_catch_nothing_up():
    clock = FakeClock()
    log = []
    tasks = [TaskSpec("control", 1000, 0, 300), TaskSpec("slow", 1, 0, 100)]
    ex = Executive(1000, tasks, _recording(["control", "slow"], log), clock)
    for tick in range(3000):
        ex.run_cycle(tick)
    assert [t for n, t in log if n == "slow"] == [0, 1000, 2000] and ex.caught_up == 0


def test_an_untimed_executive_runs_the_same_tasks_and_counts_without_reading_the_clock():
    """timed=False (the in-process loop): the same tasks in the same order, slips, skipped and rejected
    ticks, catch-up and run counts as a timed executive; the clock is never read."""
    class NoClock(FakeClock):
        def now_ns(self):
            raise AssertionError("an untimed executive read the clock")

    tasks = [TaskSpec("control", 1000, 0, 300), TaskSpec("slow", 10, 52, 100)]   # due on 52: skipped
    ticks = list(range(0, 50)) + list(range(55, 120)) + [119, 118] + list(range(120, 300))
    logs, perfs = [], []
    for timed, clock in ((True, FakeClock()), (False, NoClock())):
        log = []
        ex = Executive(1000, tasks, _recording(["control", "slow"], log), clock, timed=timed)
        accepted = [ex.run_cycle(t) for t in ticks]
        logs.append((log, accepted))
        s = ex.summary()
        perfs.append({k: s[k] for k in ("cycles", "cycles_run", "ticks_skipped", "slips", "rejected_ticks")}
                     | {"runs": [s["tasks"][n]["runs"] for n in ("control", "slow")],
                        "caught_up": s["slow_tasks_caught_up"]})
    assert logs[0] == logs[1] and perfs[0] == perfs[1]
    assert perfs[1]["slips"] == 1 and perfs[1]["rejected_ticks"] == 2 and perfs[1]["caught_up"] == 1


def test_the_fcs_nodes_checkpoint_runs_on_the_first_tick_after_a_skipped_due_tick():
    """Issue 20: the 1 Hz checkpoint (tick 500 of each second) is never lost when its tick is skipped: the
    node's own task table, its checkpoint task capturing the state of the step the first cycle after ran."""
    from fcs.app.node import FcsNode
    from fcs.law.mission import load_mission
    from hostile import trim_sample
    from sim_bridge.plant.scenario import scenario_path

    class Link:
        def __init__(self):
            self.sample, self.have_new = trim_sample(0), False

        def send_command(self, cmd):
            return True

    class Checkpoints:
        def __init__(self):
            self.steps = []

        def capture(self, state, meta):
            self.steps.append(meta["step"])

    link, ck = Link(), Checkpoints()
    node = FcsNode(load_mission(scenario_path("fig2"), 3.0), link, FakeClock(), features=("checkpoint",),
                   checkpoint=ck)
    for tick in list(range(0, 499)) + list(range(504, 1600)):    # 499..503 skipped: 500 was due
        link.sample, link.have_new = trim_sample(tick), True
        node.cycle(tick)
    assert ck.steps == [504, 1500]
