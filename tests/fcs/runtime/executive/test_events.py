"""Event ring (bounded, counted drops, FIFO) and the warning throttle."""
from fcs.runtime.executive.events import EV_SLIP, EV_TASK_OVERRUN, WarningRing, WarnThrottle


def test_ring_fifo_drain_and_drop_count():
    r = WarningRing(capacity=3)
    for k in range(5):
        r.push(EV_TASK_OVERRUN, k, 0, 100 + k, 50, 0)
    assert r.dropped == 2 and r.pushed == 3 and len(r) == 3
    evs = r.drain()
    assert [e.tick for e in evs] == [0, 1, 2]
    assert evs[0].name == "task_overrun" and evs[0].value == 100
    assert r.drain() == []
    r.push(EV_SLIP, 9, -1, 3, 0, 0)    # wraps around the buffer
    r.push(EV_SLIP, 10, -1, 4, 0, 0)
    assert [e.value for e in r.drain(max_events=1)] == [3]
    assert [e.value for e in r.drain()] == [4]


def test_throttle_isolated_problems_each_emit():
    th = WarnThrottle(penalty=10, cap=100, max_silence_ticks=1000)
    assert th.admit(0) == 0
    for _ in range(10):
        th.relax()
    assert th.level == 0
    assert th.admit(11) == 0


def test_throttle_burst_is_suppressed_and_counted():
    th = WarnThrottle(penalty=10, cap=100, max_silence_ticks=1000)
    emitted = [th.admit(t) for t in range(50)]   # an overrun every tick, no good cycles
    assert emitted[0] == 0 and all(e == -1 for e in emitted[1:])
    assert th.level == 100 and th.suppressed == 49
    assert th.admit(1000) == 49                   # max silence reached: one event, with count
    for _ in range(100):
        th.relax()
    assert th.admit(1001) == 0                    # relaxed by good cycles: emits again
