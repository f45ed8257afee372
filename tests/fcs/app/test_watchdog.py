"""The flight computer's own watchdogs (fcs.app.watchdog): a stall of the process, a sample too old for
its tick, a cycle that ran past the sensor timeout. The real node's control task over a scripted link,
on a fake clock: exact, and independent of the machine's speed."""
from __future__ import annotations

from fcs.app.node import FcsNode
from fcs.app.watchdog import CycleWatchdog
from fcs.law.mission import load_mission
from fcs.law.records import MODE_SAFE, ActuatorCommand
from fcs.runtime.executive.clock import FakeClock
from hostile import trim_sample
from sim_bridge.plant.scenario import scenario_path

MS = 1_000_000


class ScriptedLink:
    """The attributes FcsNode uses of a link; `queue` holds the samples the next drain() delivers (the
    pacer drains before the cycle starts), and `stop_inside_ns` advances the clock inside the law's step
    (the process stopped within the control task)."""

    def __init__(self, clock: FakeClock) -> None:
        self.clock = clock
        self.sample = trim_sample(0)
        self.have_new = False
        self.last_rx_ns = 0
        self.queue: list = []
        self.sent: list[ActuatorCommand] = []
        self.modes: list[bool] = []
        self.stop_inside_ns = 0

    def drain(self) -> None:
        for s in self.queue:
            self.sample = s
            self.have_new = True
            self.last_rx_ns = self.clock.now_ns()
        self.queue = []

    def stopped_inside(self) -> None:
        if self.stop_inside_ns:
            self.clock.advance(self.stop_inside_ns)
            self.stop_inside_ns = 0

    def send_command(self, cmd) -> bool:
        c = ActuatorCommand()
        c.copy_from(cmd)
        self.sent.append(c)
        return True

    def announce_mode(self, safe: bool) -> None:
        self.modes.append(safe)


def _node():
    clock = FakeClock(1_000 * MS)
    link = ScriptedLink(clock)
    node = FcsNode(load_mission(scenario_path("fig2"), 5.0), link, clock, realtime=True, sensor_timeout_ms=20.0)
    step = node.fc.step

    def stepping(s, tick):
        link.stopped_inside()
        return step(s, tick)
    node.fc.step = stepping
    return node, link, clock


def _tick(node, link, clock, tick: int, *steps: int) -> None:
    """What the pacer does (fcs.app.pacer: the datagrams read, the cycle started), then the cycle."""
    link.queue = [trim_sample(s) for s in steps]
    clock.set(1_000 * MS + tick * MS)
    link.drain()
    node.cycle(tick)


def test_a_stall_goes_to_safe_mode_ignores_what_waited_and_reseeds_from_a_fresh_sample():
    node, link, clock = _node()
    for k in range(100):
        _tick(node, link, clock, k, k)
    assert len(link.sent) == 100 and node.safe_entries == 0
    # stopped for 1 s: the next cycle is tick 1100; the socket still holds the samples of the stall's start
    _tick(node, link, clock, 1100, 100, 101, 102)
    w = node.watchdog
    assert w.stalls == 1 and w.longest_stall_ticks == 1001
    assert node.fc.safe_mode and node.safe_entries == 1 and link.modes == [True]
    assert len(link.sent) == 100                      # nothing computed from what waited
    for k in range(1101, 1105):                       # more old samples, then none: still safe
        _tick(node, link, clock, k, 103 + k - 1101)
    assert len(link.sent) == 100 and w.stale_samples == 1 + 4  # the newest of each drain is judged
    _tick(node, link, clock, 1105, 1105)              # a fresh one: re-seeded, control resumes
    assert not node.fc.safe_mode and link.modes == [True, False]
    assert [c.step for c in link.sent[100:]] == [1105]
    assert link.sent[-1].mode != MODE_SAFE
    assert node.summary()["watchdog"]["stalls"] == 1


def test_a_sample_too_old_for_its_tick_is_not_acted_on_even_without_a_stall():
    node, link, clock = _node()
    for k in range(50):
        _tick(node, link, clock, k, k)
    _tick(node, link, clock, 50, 50 - 21)             # 21 ms old: beyond the 20 ms limit
    assert node.watchdog.stale_samples == 1 and node.fc.safe_mode and len(link.sent) == 50
    _tick(node, link, clock, 51, 51 - 20)             # 20 ms old: still usable, and it ends safe mode
    assert not node.fc.safe_mode and link.sent[-1].step == 51   # the command is for its cycle (tick 51)
    assert node.fc.signals.sample_step == 31                        # ... computed from the 20 ms old sample


def test_a_cycle_stopped_inside_the_control_task_sends_no_command():
    node, link, clock = _node()
    for k in range(10):
        _tick(node, link, clock, k, k)
    link.stop_inside_ns = 30 * MS                      # SIGSTOP between reading the sample and sending
    _tick(node, link, clock, 10, 10)
    assert len(link.sent) == 10 and node.watchdog.suppressed_commands == 1
    _tick(node, link, clock, 41, 41)                   # the next cycle is a stall: safe mode, then fresh
    assert node.watchdog.stalls == 1 and len(link.sent) == 11 and link.sent[-1].step == 41


def test_the_watchdog_counts_exactly_at_its_limit():
    w = CycleWatchdog(period_ns=MS, limit_ns=20 * MS)
    assert w.cycle(0, 0) == 0 and w.cycle(20, 20 * MS) == 0 and w.cycle(41, 41 * MS) == 21
    assert w.fresh(21, 41, 41 * MS) and not w.fresh(20, 41, 41 * MS)
    assert not w.overdue(61 * MS) and w.overdue(61 * MS + 1)
    assert (w.stalls, w.stale_samples, w.suppressed_commands) == (1, 1, 1)


def test_an_overrun_goes_to_the_telemetry_with_its_own_tasks_code():
    """The executive's overrun events name their task by id; the node's 1 Hz events task passes each on
    with that task's code (the recording then says which task overran, not always "control")."""
    from fcs.app.node import TASK_OVERRUN_EVENTS
    from fcs.runtime.executive.events import EV_SLIP, EV_TASK_OVERRUN
    node = _node()[0]
    told = []
    node._events = type("Told", (), {"event": lambda self, code, value: told.append((code, value))})()
    names = [t.name for t in node.tasks]
    for name in names:
        node.exec.events.push(EV_TASK_OVERRUN, 7, names.index(name), 350, 300, 0)
    node.exec.events.push(EV_SLIP, 9, -1, 2, 0, 0)
    node._exec_events(10, 0)
    assert told == [(TASK_OVERRUN_EVENTS[n], 350) for n in names] + [(EV_SLIP, 2)]
