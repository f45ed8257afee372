"""The loops' real-time policy (fcs.runtime.executive.rt_policy) and the host's steal (steal.py).

The policy is taken in a child process (mlockall(MCL_FUTURE) would lock the whole test session's memory);
where the OS refuses SCHED_FIFO the child says so in its one line, and the test that needs it skips
with that line as the reason."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from fcs.runtime.executive.rt_policy import apply_loop_policy, plan_cpus
from fcs.runtime.executive.steal import StealMeter, format_steal, read_cpu_ticks

_CHILD = ("import json, os; from fcs.runtime.executive.rt_policy import apply_loop_policy; "
          "s = apply_loop_policy(True, 42, None); "
          "print(json.dumps({'line': s.line, 'fifo': s.fifo, 'locked': s.locked, "
          "'policy': os.sched_getscheduler(0) == os.SCHED_FIFO, 'prio': os.sched_getparam(0).sched_priority}))")


def test_each_loop_gets_its_own_cpu_only_when_there_is_one_more_for_the_helpers():
    assert plan_cpus(("plant", "fcs"), {0, 1}) == {"fcs": None, "plant": None}
    assert plan_cpus(("plant", "fcs"), {0, 1, 2, 3}) == {"fcs": 3, "plant": 2}
    assert plan_cpus(("fcs", "plant", "standby"), {0, 1, 2}) == {"fcs": None, "plant": None, "standby": None}
    assert plan_cpus(("fcs", "plant", "standby"), {4, 5, 6, 7}) == {"fcs": 7, "plant": 6, "standby": 5}


def test_no_rt_takes_nothing_and_says_so():
    s = apply_loop_policy(enabled=False)
    assert not s.fifo and not s.locked and s.cpu is None
    assert s.line.startswith("real time off (--no-rt)")


@pytest.mark.process
def test_the_policy_takes_sched_fifo_and_locks_memory_where_the_os_allows_it():
    r = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    print(got["line"])
    assert got["line"].startswith("real time: ")
    if not got["fifo"]:
        assert "SCHED_FIFO refused" in got["line"] or "not available" in got["line"]
        pytest.skip(f"the OS refuses real-time scheduling here: {got['line']}")
    assert got["policy"] and got["prio"] == 42 and "SCHED_FIFO 42" in got["line"]
    assert got["locked"] == ("memory locked" in got["line"])


def test_steal_is_a_share_of_the_cpu_time_between_start_and_stop():
    ticks = read_cpu_ticks()
    assert ticks is not None and ticks[0] >= ticks[1] >= 0
    m = StealMeter().start()
    sum(range(200_000))
    r = m.stop()
    assert r["available"] and 0.0 <= r["steal_pct"] <= 100.0 and r["window_s"] >= 0.0
    assert format_steal(r).startswith("steal ") and "CPU-s" in format_steal(r)
    assert format_steal(None) == "steal not reported"
