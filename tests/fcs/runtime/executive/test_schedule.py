"""Task-table validation: good tables pass with the right load; bad ones name the task."""
import dataclasses

import pytest

from fcs.runtime.executive.schedule import ScheduleError, TaskSpec, period_ns_for_rate, validate_schedule


def good_table():
    return [TaskSpec("ctrl", 1000, 0, 300), TaskSpec("nav", 500, 1, 200),
            TaskSpec("tlm", 50, 3, 250), TaskSpec("gc", 1, 7, 400)]


def test_good_table_reports_exact_worst_tick():
    info = validate_schedule(1000, good_table())
    assert info.divisors == (1, 2, 20, 1000)
    assert info.hyperperiod_ticks == 1000
    assert info.period_ns == 1_000_000
    # tick 3: ctrl + nav (3 % 2 == 1) + tlm (3 % 20 == 3) = 750 us; gc (tick 7) lands with
    # ctrl + nav only (7 % 20 != 3) = 900 us, which is the heaviest tick.
    assert info.worst_load_us == 900
    assert info.worst_tick == 7
    assert set(info.worst_tick_tasks) == {"ctrl", "nav", "gc"}


def test_task_spec_is_frozen():
    t = TaskSpec("a", 100)
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.rate_hz = 5


@pytest.mark.parametrize("bad, pattern", [
    (TaskSpec("odd", 300, 0, 10), r"task 'odd': rate 300 Hz does not divide the base rate"),
    (TaskSpec("fast", 2000, 0, 10), r"task 'fast': rate 2000 Hz exceeds the base rate"),
    (TaskSpec("neg", -10, 0, 10), r"task 'neg': rate_hz must be a positive number"),
    (TaskSpec("nanrate", float("nan"), 0, 10), r"task 'nanrate': rate_hz must be"),
    (TaskSpec("zero_budget", 100, 0, 0), r"task 'zero_budget': budget_us must be positive"),
    (TaskSpec("neg_budget", 100, 0, -3), r"task 'neg_budget': budget_us must be positive"),
    (TaskSpec("fat", 100, 0, 1500), r"task 'fat': budget 1500 us exceeds the base period 1000"),
    (TaskSpec("late", 100, 10, 10), r"task 'late': offset 10 out of range 0..9"),
    (TaskSpec("early", 100, -1, 10), r"task 'early': offset -1 out of range"),
    (TaskSpec("frac", 100, 1.5, 10), r"task 'frac': offset must be an integer"),
    (TaskSpec("", 100, 0, 10), r"task name must be a non-empty string"),
])
def test_bad_task_is_named(bad, pattern):
    with pytest.raises(ScheduleError, match=pattern):
        validate_schedule(1000, [TaskSpec("ok", 1000, 0, 10), bad])


def test_duplicate_name_is_named():
    with pytest.raises(ScheduleError, match=r"task 'nav': duplicate task name"):
        validate_schedule(1000, [TaskSpec("nav", 100, 0, 10), TaskSpec("nav", 50, 1, 10)])


def test_overbooked_tick_names_tasks_and_tick():
    tasks = [TaskSpec("ctrl", 1000, 0, 600), TaskSpec("tlm", 100, 4, 300),
             TaskSpec("log", 10, 4, 200)]
    # ctrl alone fits; ctrl + tlm = 900 fits; tick 4 (mod 100) also carries log: 1100 us
    with pytest.raises(ScheduleError, match=r"task 'ctrl': tick 4 \(mod 100\) is overbooked: "
                                           r"budgets of ctrl, tlm, log sum to 1100 us"):
        validate_schedule(1000, tasks)


def test_offsets_spread_load_so_same_budgets_fit():
    spread = [TaskSpec("a", 500, 0, 600), TaskSpec("b", 500, 1, 600)]
    assert validate_schedule(1000, spread).worst_load_us == 600
    clash = [TaskSpec("a", 500, 0, 600), TaskSpec("b", 500, 0, 600)]
    with pytest.raises(ScheduleError, match="overbooked"):
        validate_schedule(1000, clash)


def test_reserve_counts_against_the_period():
    tasks = [TaskSpec("ctrl", 1000, 0, 900)]
    validate_schedule(1000, tasks, reserve_us=100)
    with pytest.raises(ScheduleError, match=r"task 'ctrl'.*reserve 101 us"):
        validate_schedule(1000, tasks, reserve_us=101)


def test_fractional_rates_and_bad_base_rates():
    info = validate_schedule(1000, [TaskSpec("slow", 0.5, 1999, 10)])
    assert info.divisors == (2000,)
    with pytest.raises(ScheduleError, match="base rate"):
        validate_schedule(0, [TaskSpec("a", 1)])
    with pytest.raises(ScheduleError, match="whole-ns"):
        period_ns_for_rate(3)
    with pytest.raises(ScheduleError, match="empty"):
        validate_schedule(1000, [])
    with pytest.raises(ScheduleError, match="must be TaskSpec"):
        validate_schedule(1000, [("a", 1, 0, 10)])
