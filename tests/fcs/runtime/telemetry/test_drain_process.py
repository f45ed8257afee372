"""The drain runs in its own process: it dying, stalling or not starting never touches the hot
path; the control process does no drain work; shared memory never leaks."""
import os
import signal
import threading
import time

import pytest

from fcs.runtime.telemetry import drain_supervisor
from sim_bridge.tools.bench.telemetry import _other_threads_cpu_s, bench_schema, run_telemetry_benchmark
from fcs.runtime.telemetry.events import EV_MODE_CHANGE
from sim_bridge.tools.telemetry.readback import read_rrd
from fcs.runtime.telemetry.recorder import TelemetryRecorder
from fcs.runtime.telemetry.schema import TelemetrySchema
from fcs.runtime.telemetry.shm_segment import segment_prefix
from fcs.runtime.telemetry.sink import SinkConfig

pytestmark = pytest.mark.process  # the recorder's drain is a process of its own


APP = "hsv-hil-test"
SCHEMA = TelemetrySchema.from_tuples([("/test/a", "a", (255, 0, 0), "ft"),
                                      ("/test/b", "b", (0, 255, 0), "deg")])


def push_rows(rec, start, n, schema=SCHEMA):
    row = schema.new_row()
    ok = 0
    for i in range(start, start + n):
        row[:] = i
        ok += rec.push(i * 1_000_000, 1_700_000_000_000_000_000 + i, row)
    return ok


def wait_for(predicate, timeout_s=20.0, what="condition"):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"{what} not reached within {timeout_s} s"
        time.sleep(0.02)


def no_blocks_left():
    return not [n for n in os.listdir("/dev/shm") if n.startswith(segment_prefix())]


def test_normal_run_uses_a_child_process_and_leaves_no_shared_memory(tmp_path):
    rrd = tmp_path / "run.rrd"
    rec = TelemetryRecorder(APP, "rid-child", SCHEMA, SinkConfig(rrd_path=rrd),
                            telemetry_rate_hz=1000.0).start()
    assert rec.drain_pid not in (None, os.getpid())
    assert os.path.exists(f"/dev/shm/{rec.shm_name}")
    assert push_rows(rec, 0, 100) == 100
    summary = rec.close()
    assert summary["drain_exit_code"] == 0 and summary["rows_sent"] == 100
    assert summary["drain_pid"] == rec.drain_pid and summary["problems"] == []
    assert not os.path.exists(f"/dev/shm/{rec.shm_name}") and no_blocks_left()
    assert read_rrd(rrd).rows("/test/a") == 100


def test_drain_process_dying_mid_run_is_reported_once_and_pushes_go_on(tmp_path):
    rrd = tmp_path / "run.rrd"
    rec = TelemetryRecorder(APP, "rid-dies", SCHEMA, SinkConfig(rrd_path=rrd),
                            telemetry_rate_hz=1000.0, ring_capacity=64, event_capacity=4).start()
    assert push_rows(rec, 0, 20) == 20
    wait_for(lambda: rec.summary()["rows_sent"] == 20, what="first rows sent")
    os.kill(rec.drain_pid, signal.SIGKILL)
    wait_for(lambda: any("died" in p for p in rec.problems), what="death reported")

    # The hot path does not notice: the ring takes 64 more rows, then drops and counts.
    assert push_rows(rec, 20, 200) == 64
    assert sum(rec.push_event(EV_MODE_CHANGE, 1.0, 0, 0) for _ in range(6)) == 4
    assert rec.enabled
    for _ in range(3):
        rec.summary()
    summary = rec.close()
    died = [p for p in summary["problems"] if "died" in p]
    assert len(died) == 1 and str(rec.drain_pid) in died[0] and "-9" in died[0]
    assert summary["rows_sent"] == 20 and summary["rows_pushed"] == 84
    assert summary["rows_dropped"] == 136 and summary["events_dropped"] == 2
    assert summary["drain_exit_code"] == -signal.SIGKILL
    assert no_blocks_left()
    assert read_rrd(rrd).rows("/test/a") == 20  # what was sent before the death is readable


@pytest.mark.parametrize("python, expected", [("/nonexistent/python3", "could not start"),
                                              ("/bin/false", "exited at start-up")])
def test_drain_process_that_cannot_start_leaves_the_hot_path_alone(tmp_path, monkeypatch,
                                                                   python, expected):
    monkeypatch.setattr(drain_supervisor, "PYTHON_EXECUTABLE", python)
    rec = TelemetryRecorder(APP, "rid-nostart", SCHEMA, SinkConfig(rrd_path=tmp_path / "x.rrd"),
                            telemetry_rate_hz=1000.0, ring_capacity=8).start()
    assert rec.enabled  # pushes go into the ring as usual ...
    assert push_rows(rec, 0, 20) == 8  # ... and drop, counted, once it is full
    summary = rec.close()
    assert len(summary["problems"]) == 1 and expected in summary["problems"][0]
    assert summary["enabled"] is False and summary["rows_dropped"] == 12
    assert no_blocks_left()


def test_a_stalled_drain_is_reported_and_close_stays_bounded(tmp_path):
    rec = TelemetryRecorder(APP, "rid-stall", SCHEMA, SinkConfig(rrd_path=tmp_path / "s.rrd"),
                            telemetry_rate_hz=1000.0, drain_period_s=0.01)
    rec.stall_after_s = 0.3
    rec.start()
    push_rows(rec, 0, 10)
    wait_for(lambda: rec.summary()["rows_sent"] == 10, what="rows sent")
    os.kill(rec.drain_pid, signal.SIGSTOP)  # frozen, not dead
    try:
        wait_for(lambda: any("stalled" in p for p in rec.summary()["problems"]), timeout_s=10,
                 what="stall reported")
        assert push_rows(rec, 10, 10) == 10
        t0 = time.monotonic()
        summary = rec.close(timeout_s=1.0)
        assert time.monotonic() - t0 < 6.0
    finally:
        try:
            os.kill(rec.drain_pid, signal.SIGCONT)
        except ProcessLookupError:
            pass
    assert any("did not finish within 1.0 s; killed" in p for p in summary["problems"])
    assert summary["drain_exit_code"] == -signal.SIGKILL
    assert no_blocks_left()


def test_unsendable_event_format_and_too_many_sources_are_clear_errors(tmp_path):
    from fcs.runtime.telemetry.events import default_event_table

    table = default_event_table()
    table.register(5, "INFO", lambda v: f"x {v}")  # a lambda cannot reach the drain process
    rec = TelemetryRecorder(APP, "rid-lambda", SCHEMA, SinkConfig(rrd_path=tmp_path / "l.rrd"),
                            event_table=table)
    with pytest.raises(ValueError, match="module-level functions"):
        rec.start()
    assert no_blocks_left()
    sources = TelemetryRecorder(APP, "rid-sources", SCHEMA)
    for _ in range(TelemetryRecorder.max_event_sources - 1):  # push_event's ring is the first
        sources.new_event_source()
    with pytest.raises(RuntimeError, match="max_event_sources"):
        sources.new_event_source()


def test_busy_drain_does_its_work_outside_the_control_process(tmp_path):
    """1 kHz x 48 channels: the drain burns CPU in its own process; this process's threads
    other than the control thread stay idle (in-process drain threads showed ~0.4 s here)."""
    schema = bench_schema(48)
    rec = TelemetryRecorder(APP, "rid-busy", schema, SinkConfig(rrd_path=tmp_path / "b.rrd"),
                            telemetry_rate_hz=1000.0).start()
    others = [t.name for t in threading.enumerate() if t is not threading.main_thread()]
    assert "telemetry-status" in others and "telemetry-drain" not in others
    cpu0, drain0 = _other_threads_cpu_s(), rec.summary()["drain_cpu_s"]
    row = schema.new_row()
    for i in range(1500):  # 1.5 s of a paced 1 kHz loop, every step kept
        row[:] = i
        rec.push(i * 1_000_000, time.time_ns(), row)
        time.sleep(0.001)
    wait_for(lambda: rec.summary()["rows_sent"] == 1500, what="all rows sent")
    cpu1, drain1 = _other_threads_cpu_s(), rec.summary()["drain_cpu_s"]
    summary = rec.close()
    assert summary["rows_dropped"] == 0 and summary["problems"] == []
    print(f"drain process CPU {drain1 - drain0:.3f} s; other threads here {cpu1 - cpu0:.3f} s")
    assert drain1 - drain0 >= 0.03           # the work happened, in the drain process ...
    assert cpu1 - cpu0 <= 0.02               # ... not in this one (10 ms clock ticks)

    result = run_telemetry_benchmark(duration_s=1.0, telemetry_rate_hz=1000.0, n_channels=48,
                                     segments=10)
    print({k: result[k] for k in ("compute_off_us_median", "compute_on_us_median",
                                  "compute_off_us_p99", "compute_on_us_p99",
                                  "telemetry_overhead_pct", "telemetry_overhead_p99_pct",
                                  "push_median_ns", "drain_cpu_s",
                                  "control_process_other_threads_cpu_s")})
    assert result["rows_sent"] == 500 and result["rows_dropped"] == 0
    assert result["control_process_other_threads_cpu_s"] <= 0.02
    assert result["drain_cpu_s"] > 0 and result["problems"] == []


def _thread_sched(pid):
    """[(tid, nice, policy, cpus)] of every thread of process pid (Linux /proc)."""
    out = []
    for tid in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{tid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        out.append((int(tid), int(fields[16]), int(fields[38]), os.sched_getaffinity(int(tid))))
    return out


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or (os.cpu_count() or 1) < 2,
                    reason="needs Linux affinity and 2 CPUs")
def test_drain_does_not_inherit_the_loop_thread_cpu_priority_or_policy(tmp_path):
    """Started from a loop thread pinned to CPU 0 (and SCHED_FIFO where permitted), every
    thread of the drain process runs SCHED_OTHER, nice >= 5, off CPU 0."""
    found = {}

    def loop_thread():
        os.sched_setaffinity(0, {0})
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            found["fifo"] = True
        except (OSError, AttributeError):
            found["fifo"] = False
        rec = TelemetryRecorder(APP, "rid-sched", SCHEMA, SinkConfig(rrd_path=tmp_path / "p.rrd"))
        rec.start()
        try:
            found["threads"] = _thread_sched(rec.drain_pid)
            found["scheduling"] = rec.drain_scheduling
        finally:
            found["summary"] = rec.close()

    th = threading.Thread(target=loop_thread)
    th.start()
    th.join(60)
    assert not th.is_alive() and found["summary"]["problems"] == []
    print(found["scheduling"], "(loop thread was SCHED_FIFO)" if found["fifo"] else "")
    assert len(found["threads"]) >= 2  # rerun's threads are checked too, not just the main one
    for tid, nice, policy, cpus in found["threads"]:
        assert policy == os.SCHED_OTHER, (tid, policy)
        assert nice >= 5, (tid, nice)
        assert 0 not in cpus and cpus, (tid, cpus)
    assert "SCHED_OTHER" in found["scheduling"]


def test_a_producer_thread_pushing_through_close_never_fails(tmp_path):
    rrd = tmp_path / "c.rrd"
    rec = TelemetryRecorder(APP, "rid-close-race", SCHEMA, SinkConfig(rrd_path=rrd)).start()
    source = rec.new_event_source()
    errors, pushed, tries, stop = [], [0], [0], threading.Event()

    def link_thread():
        i = 0
        try:
            while not stop.is_set():
                pushed[0] += source.push(EV_MODE_CHANGE, float(i), i * 1_000_000, 0)
                i += 1
                tries[0] = i
                if i % 50 == 0:
                    time.sleep(0.001)
        except Exception as exc:  # the hot path must never raise
            errors.append(exc)

    th = threading.Thread(target=link_thread)
    th.start()

    def wait_tries(n: int) -> None:      # on the pushing thread's own count, whatever the machine's speed
        deadline = time.monotonic() + 30.0
        while tries[0] < n and th.is_alive() and time.monotonic() < deadline:
            time.sleep(0.005)
        assert tries[0] >= n, f"the pushing thread made {tries[0]} pushes, {n} awaited"

    wait_tries(500)                      # events are flowing into the ring when it closes
    summary = rec.close()
    wait_tries(tries[0] + 500)           # it goes on pushing into the (now process-local) ring after close
    stop.set()
    th.join(10)
    assert errors == [] and not th.is_alive()
    assert summary["events_sent"] > 0 and summary["problems"] == []
    assert no_blocks_left()
    assert read_rrd(rrd).rows("/events") == summary["events_sent"]
