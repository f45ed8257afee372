"""The sample pacer (fcs.app.pacer): cycles start on their sample's arrival, or at the deadline on the
flight computer's own grid, stale. On a fake clock and a scripted wire, with the real node and executive:
exact, and independent of the machine's speed."""
from __future__ import annotations

import pytest

from fcs.app.node import FcsNode
from fcs.app.pacer import BLOCK, WAIT_READS, SamplePacer
from fcs.icd.endpoint import NONE
from fcs.law.mission import load_mission
from fcs.runtime.executive.clock import FakeClock
from hostile import trim_sample
from sim_bridge.plant.scenario import scenario_path

MS = 1_000_000
US = 1_000
T0 = 5_000 * MS          # the fcs's clock when the plant's step 0 began (the pacer never learns this)


class ScriptedWire:
    """The link and its endpoint as the pacer and the node use them. `arrivals` is a list of
    (arrival time [ns, fcs clock], step or None for a datagram that is not a sample), in time order."""

    def __init__(self, clock: FakeClock, arrivals) -> None:
        self.clock = clock
        self.arrivals = list(arrivals)
        self.sample = trim_sample(0)
        self.have_new = False
        self.last_rx_ns = 0
        self.on_sample = None
        self.sent = []
        self.modes = []
        self.ep = self
        self.reads = 0
        self._got = None

    # the endpoint
    def fileno(self) -> int:
        return 3

    def recv_nowait(self) -> int:
        if not self.arrivals or self.arrivals[0][0] > self.clock.now_ns():
            return NONE
        self._got = self.arrivals.pop(0)
        self.reads += 1
        return 82

    def pending(self) -> bool:
        return bool(self.arrivals) and self.arrivals[0][0] <= self.clock.now_ns()

    def wait_readable(self, fd: int, deadline_ns: int) -> bool:
        """ppoll on the fake clock: to the next arrival if it comes by the deadline, else to the deadline."""
        now = self.clock.now_ns()
        if fd >= 0 and self.arrivals and self.arrivals[0][0] <= deadline_ns:
            self.clock.set(max(now, self.arrivals[0][0]))
            return True
        self.clock.set(max(now, deadline_ns))
        return False

    # the link
    def handle(self, n: int) -> int:
        t, step = self._got
        if step is None:
            return 1
        s = trim_sample(step)
        s.stamp_ns = 7          # the plant's stamps are not used: another machine's clock
        self.sample = s
        self.have_new = True
        self.last_rx_ns = self.clock.now_ns()
        self.on_sample(t)
        return 0

    def send_command(self, cmd) -> bool:
        self.sent.append(cmd.step)
        return True

    def announce_mode(self, safe: bool) -> None:
        self.modes.append(safe)


def on_time(steps, late_us=50, extra=()):
    """Sample k arriving late_us after its step began (dict extra: step -> other lateness [us], or None:
    lost)."""
    extra = dict(extra)
    out = []
    for k in steps:
        us = extra.get(k, late_us)
        if us is not None:
            out.append((T0 + k * MS + us * US, k))
    return sorted(out)


def flight(arrivals, n_cycles, deadline_us=400.0, stall_at=None):
    """The real fcs node in real time on the pacer, `n_cycles` executive cycles."""
    clock = FakeClock(T0 - 2 * MS)
    wire = ScriptedWire(clock, arrivals)
    node = FcsNode(load_mission(scenario_path("fig2"), 5.0), wire, clock, realtime=True)
    pacer = SamplePacer(node.exec.period_ns, deadline_us, wire, node.exec.perf, node.phases,
                        now_ns=clock.now_ns, wait_readable=wire.wait_readable)
    clock.set(wire.arrivals[0][0])           # hello_until_first_sample: the first sample is read
    wire.handle(wire.recv_nowait())
    pacer.start()
    node.exec.ticker = pacer
    ticks = []
    for c in range(n_cycles):
        tick = pacer.wait_next()
        ticks.append(tick)
        node.exec.run_cycle(tick, pacer.deadline_ns)
        if stall_at is not None and tick == stall_at[0]:
            clock.advance(stall_at[1])       # the process did not run for this long
    return node, pacer, wire, ticks


def test_samples_on_time_start_every_cycle_on_their_own_sample():
    node, pacer, wire, ticks = flight(on_time(range(300)), 299)
    assert ticks == list(range(299))
    assert (pacer.fresh_ticks, pacer.stale_ticks, pacer.late_samples) == (299, 0, 0)
    assert node.fc.stale_cycles == 0 and wire.sent == list(range(299))
    assert pacer.grid_ns == T0 + 50 * US       # the earliest arrival after its step, on the fcs's clock
    perf = node.exec.perf.summary()
    assert perf["late_samples"] == 0 and perf["slips"] == 0
    assert perf["period_error_us"]["max"] == 0.0   # each cycle started the moment its sample came


def test_a_sample_after_its_deadline_makes_one_stale_cycle_and_one_late_sample_exactly():
    # sample 100 comes 450 us after its step began: 400 us after the grid is the deadline, 50 us early is
    # the grid, so it is 400 us late for it: just beyond; sample 200 is 399 us late: just in time
    node, pacer, wire, ticks = flight(on_time(range(300), extra={100: 450 + 1, 200: 449}), 299)
    assert ticks == list(range(299))
    assert pacer.stale_ticks == 1 and pacer.late_samples == 1 and pacer.fresh_ticks == 298
    assert node.fc.stale_cycles == 1                            # the law ran once on an old sample: tick 100
    assert node.rec.value(100, "fcs_sample_step") == 99         # ... sample 99
    assert node.exec.perf.summary()["late_samples"] == 1
    assert wire.sent == list(range(299))                        # every cycle sent its command


def test_a_lost_sample_is_a_stale_cycle_and_not_a_late_sample():
    node, pacer, wire, ticks = flight(on_time(range(300), extra={150: None}), 299)
    assert ticks == list(range(299))
    assert (pacer.stale_ticks, pacer.late_samples, node.fc.stale_cycles) == (1, 0, 1)


def test_after_a_stall_the_cycle_runs_on_the_newest_sample_and_the_gap_is_one_slip():
    node, pacer, wire, ticks = flight(on_time(range(300)), 280, stall_at=(100, 5 * MS + 300 * US))
    i = ticks.index(100)
    assert ticks[i + 1] == 105          # samples 101..105 waited in the socket: the newest wins
    perf = node.exec.perf.summary()
    assert perf["slips"] == 1 and perf["ticks_skipped"] == 4
    assert pacer.stale_ticks == 0 and pacer.late_samples == 0
    assert wire.sent[wire.sent.index(100) + 1] == 105


def test_after_a_stall_longer_than_the_sockets_backlog_the_cycle_runs_at_the_clocks_tick():
    # a 50 ms stop: the socket kept samples 101-120 and dropped 121-150 (full); the newest read (120) is
    # 30 ms old when the process runs again, so the cycle runs at the clock's tick, stale, and the stall
    # is one gap of the whole stop: no command for a tick already past goes out
    lost = {k: None for k in range(121, 151)}
    node, pacer, wire, ticks = flight(on_time(range(300), extra=lost), 120, stall_at=(100, 50 * MS + 300 * US))
    i = ticks.index(100)
    assert ticks[i + 1] == 149 and ticks[i + 2] == 150 and ticks[i + 3] == 151
    assert node.watchdog.stalls == 1 and node.watchdog.longest_stall_ticks == 49
    assert not [k for k in wire.sent if 100 < k < 149]
    assert pacer.stale_ticks == 2          # 149 (on sample 120) and 150 (lost)


def test_the_grid_follows_a_plant_clock_that_runs_slow_against_ours():
    # the plant's clock loses 20 us per 100 steps against the fcs's (200 ppm): arrivals drift later
    n = 4 * BLOCK
    arrivals = [(T0 + k * MS + 50 * US + (k * 200), k) for k in range(n + 10)]
    node, pacer, wire, ticks = flight(arrivals, n)
    assert pacer.grid_moves_later >= 2 and pacer.stale_ticks == 0
    drift_end = (n - 1) * 200
    assert T0 + 50 * US <= pacer.grid_ns <= T0 + 50 * US + drift_end


def test_a_flood_costs_a_bounded_number_of_reads_then_the_wait_sleeps_to_its_deadline():
    junk = [(T0 + 20 * MS + i * 1000, None) for i in range(10 * WAIT_READS)]   # 10 us apart, from step 20
    node, pacer, wire, ticks = flight(sorted(on_time(range(60)) + junk, key=lambda a: a[0]), 50)
    assert pacer.flood_waits >= 1
    assert pacer.stale_ticks >= 1
    reads_in_flood = wire.reads
    assert reads_in_flood <= 60 + 10 * WAIT_READS
    assert ticks[-1] >= 45


@pytest.mark.parametrize("deadline_us", [100.0, 400.0])
def test_phase_marks_of_each_cycle_are_in_order(deadline_us):
    node, pacer, wire, ticks = flight(on_time(range(200), late_us=60, extra={50: 800}), 150, deadline_us)
    ph = node.phases.summary()
    assert ph["wait"]["count"] >= 140 and all(d["min"] >= 0 for d in ph.values())
    assert ph["wake"]["max"] == 0.0      # the fake ppoll returns at the arrival itself
