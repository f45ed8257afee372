"""The cross-channel state of a redundant pair without processes: StateLayout, the CCDL over real
loopback UDP (signed chunks, forgeries and replays refused), and two lanes' nodes (fcs.app.standby.Lane
on fcs.app.node.FcsNode, each on its own fake clock) driven tick by tick by a test that plays the plant.

Every transition of a lane's cross-channel state: a snapshot applied and the cycles since replayed
(the standby then equals the active lane bit for bit), one too old for the replay ring, one of another
layout, one that arrives while the lane is active, one pending when the role changes, none sent by an
active lane in safe mode, and lockstep's compare-only path; and the role: a lane commands only while
the plant's newest sample says it is active.
"""
import select

import numpy as np
import pytest

from fcs.app.cross_channel import CrossChannelLink, LayoutError, StateLayout
from fcs.app.node import FcsNode
from fcs.app.plant_link import PlantLink
from fcs.app.standby import NO_SYNC, RING_STEPS, XCH_RATE_HZ, Lane
from fcs.icd import reasons as R
from fcs.icd.codec import FCS_COMPONENT_ID, STANDBY_SYSTEM_ID, CommandReceiver, plant_codec
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.endpoint import UdpEndpoint
from fcs.icd.signing import SigningClock
from fcs.law.mission import load_mission
from fcs.law.records import PLANT_LANE_B_ACTIVE, ActuatorCommand
from fcs.runtime.executive.clock import FakeClock
from hostile import trim_sample
from sim_bridge.plant.scenario import scenario_path

KEY = bytes(range(32))
XCH_OFFSET = 17                       # the cross_channel task's offset in FCS_TASKS (the snapshot)
XCH_SEND_OFFSET = 21                  # the cross_channel_send task's (the snapshot goes out)
XCH_EVERY = int(1000 // XCH_RATE_HZ)


def _readable(fd: int, timeout_s: float = 2.0) -> bool:
    return bool(select.select([fd], [], [], timeout_s)[0])


def test_state_layout_round_trips_and_refuses_another_layout():
    template = {"a": np.arange(3.0), "b": {"c": 2.5, "d": np.eye(2)}}
    layout = StateLayout(template)
    data = layout.pack(template)
    assert layout.n_bytes == len(data) == 8 * (3 + 1 + 4)
    back = layout.unpack(data)
    assert np.array_equal(back["a"], template["a"]) and back["b"]["c"] == 2.5 and np.array_equal(back["b"]["d"], np.eye(2))
    other = StateLayout({"a": np.arange(4.0), "b": {"c": 2.5, "d": np.eye(2)}})
    assert other.crc != layout.crc
    with pytest.raises(LayoutError):
        layout.pack({"a": np.arange(4.0), "b": {"c": 2.5, "d": np.eye(2)}})
    with pytest.raises(LayoutError):
        layout.unpack(data[:-8])


@pytest.fixture
def ccdl_pair():
    d = load_dialect()
    clock = SigningClock()
    b = CrossChannelLink(KEY, 1, clock, d)
    a = CrossChannelLink(KEY, 0, clock, d, peer=("127.0.0.1", b.port))
    yield a, b, d
    a.close()
    b.close()


def _poll_until(link, n_frames: int):
    """Poll until n_frames more datagrams have been handled (event-based); the newest snapshot or None."""
    done = None
    for _ in range(n_frames):
        assert _readable(link.ep.fileno()), "a frame of the snapshot never arrived"
        n = link.ep.recv_nowait()
        assert n >= 0
        snap = link._handle(n)
        done = snap if snap is not None else done
    return done


def test_a_snapshot_crosses_in_signed_chunks_and_forged_or_replayed_frames_are_refused(ccdl_pair):
    a, b, d = ccdl_pair
    data = bytes(range(256)) * 9 + b"tail"            # 2308 bytes: more than one frame
    frames = a.send_state(1234, 0xABCD, data)
    assert frames == -(-len(data) // a.chunk_len) > 1
    assert _poll_until(b, frames) == (1234, 0xABCD, data)
    assert b.snapshots_received == 1 and b.ep.peer is not None   # it learned lane A's address
    # a forged snapshot (another key) and the replay of a genuine one: refused and counted, never assembled
    forger = CrossChannelLink(bytes(32), 0, a.frame.clock, d, peer=("127.0.0.1", b.port))
    try:
        assert _poll_until(b, forger.send_state(1235, 0xABCD, data)) is None
    finally:
        forger.close()
    captured = UdpEndpoint(0)
    a.ep.set_peer(("127.0.0.1", captured.port))
    n = a.send_state(1236, 0xABCD, data[:100])
    assert _readable(captured.fileno())
    k = captured.recv_nowait()
    frame = bytes(captured.rx_buf[:k])
    captured.send_to(frame, ("127.0.0.1", b.port))    # the genuine frame, sent first from elsewhere
    captured.send_to(frame, ("127.0.0.1", b.port))    # and again: a replay
    assert n == 1 and _poll_until(b, 2) == (1236, 0xABCD, data[:100])
    counts = R.counts_by_name(b.counts)
    assert counts["accepted"] == frames + 1 and sum(v for k_, v in counts.items() if k_ not in ("accepted",)) >= frames + 1
    captured.close()


def test_an_incomplete_snapshot_is_dropped_and_the_next_one_completes(ccdl_pair):
    a, b, _ = ccdl_pair
    data = bytes(1000)
    cl = a.chunk_len
    # send a snapshot whose last chunk is lost: only the first n-1 frames reach lane B
    n = -(-len(data) // cl)
    lost = UdpEndpoint(0)
    a.ep.set_peer(("127.0.0.1", lost.port))
    a.send_state(10, 1, data)
    got = []
    for _ in range(n):
        assert _readable(lost.fileno())
        k = lost.recv_nowait()
        got.append(bytes(lost.rx_buf[:k]))
    for f in got[:-1]:
        lost.send_to(f, ("127.0.0.1", b.port))
    assert _poll_until(b, n - 1) is None
    a.ep.set_peer(("127.0.0.1", b.port))
    frames = a.send_state(11, 1, data)
    assert _poll_until(b, frames) == (11, 1, data)
    assert b.chunks_out_of_order == 1 and b.snapshots_received == 1
    lost.close()


class Pair:
    """Lanes A and B: real PlantLinks and CCDL on loopback, FcsNodes on fake clocks; the test is the plant."""

    def __init__(self, realtime: bool = True, seconds: float = 3.0) -> None:
        self.plant = UdpEndpoint(0)
        self.enc, rx_a = plant_codec(KEY)
        self.rxs = (rx_a, CommandReceiver(KEY, STANDBY_SYSTEM_ID, FCS_COMPONENT_ID, clock=rx_a.clock))
        self.realtime = realtime
        mission = load_mission(scenario_path("fig6"), duration_s=seconds)
        self.links = [PlantLink(KEY, ("127.0.0.1", 0), ("127.0.0.1", self.plant.port), lockstep=not realtime, lane=i)
                      for i in (0, 1)]
        d = self.links[0].d
        ccdl_b = CrossChannelLink(KEY, 1, self.links[1].enc.clock, d)
        ccdl_a = CrossChannelLink(KEY, 0, self.links[0].enc.clock, d, peer=("127.0.0.1", ccdl_b.port))
        self.lanes = [Lane(0, ccdl_a, realtime=realtime), Lane(1, ccdl_b, realtime=realtime)]
        self.clocks = [FakeClock(), FakeClock()]
        self.nodes = [FcsNode(mission, self.links[i], self.clocks[i], features=("link",), realtime=realtime,
                              lane=self.lanes[i]) for i in (0, 1)]
        self.flags = 0                      # PLANT_LANE_B_ACTIVE or 0
        self.commands = {0: [], 1: []}      # steps each lane commanded (as the plant received them)
        self.cmd = ActuatorCommand()

    def sample(self, lane: int, k: int) -> None:
        """Sample k to one lane, and wait until it is there."""
        s = trim_sample(k)
        s.V_fps += 0.01 * k                # not constant: the filters move
        s.plant_flags = self.flags
        self.plant.send_to(self.enc.encode_sensor(s), self.links[lane].ep.address)
        assert _readable(self.links[lane].ep.fileno())

    def cycle(self, lane: int, k: int, deliver: bool = True) -> None:
        """Tick k of one lane (with sample k, unless `deliver` is False: a sample it missed)."""
        if deliver:
            self.sample(lane, k)
        sent = self.lanes[lane].ccdl.snapshots_sent
        if deliver:   # the fcs process's loop (lockstep) or its pacer (real time) hands each sample to the link
            link = self.links[lane]
            link.handle(link.ep.recv_nowait())
        self.clocks[lane].set(k * 1_000_000)
        self.nodes[lane].cycle(k)
        if self.lanes[lane].ccdl.snapshots_sent > sent:     # a snapshot went out: wait until it is there
            assert _readable(self.lanes[1 - lane].ccdl.ep.fileno())
        self._read_plant()

    def both(self, ticks, missed_by_b=()) -> None:
        for k in ticks:
            self.cycle(0, k)
            self.cycle(1, k, deliver=k not in missed_by_b)

    def _read_plant(self) -> None:
        while (n := self.plant.recv_nowait()) >= 0:
            buf = self.plant.rx_buf
            lane = 1 if buf[5] == STANDBY_SYSTEM_ID else 0
            if self.rxs[lane].decode(buf, n, self.cmd) == R.ACCEPTED:
                self.commands[lane].append(self.cmd.step)

    def state(self, lane: int) -> bytes:
        return self.lanes[lane].layout.pack(self.nodes[lane].fc.state())

    def close(self) -> None:
        for x in (*self.links, *self.lanes):
            x.close()
        self.plant.close()


@pytest.fixture
def pair():
    p = Pair()
    yield p
    p.close()


def test_the_standby_takes_the_active_lanes_state_and_replays_its_cycles_since(pair):
    """Lane B missed samples 20-24 (it ran those ticks on its old sample): it has drifted. It runs ahead
    of lane A to tick 124; A's snapshot after step 117 (sent at A's tick 121) reaches it at its tick
    125: B takes A's state of 117 and replays its own cycles 118-124 on the samples it had, then runs
    125. Then the two are equal bit for bit, and the standby never commanded."""
    p = pair
    p.both(range(0, 117), missed_by_b=range(20, 25))
    b = p.lanes[1]
    assert b.syncs_applied == 1 and b.sync_step == XCH_OFFSET          # the snapshot of step 17, before the drift
    assert p.state(0) != p.state(1)
    for k in range(117, 125):
        p.cycle(1, k)
    for k in range(117, XCH_SEND_OFFSET + 101):   # A's snapshot of step 117, sent at its tick 121
        p.cycle(0, k)
    replayed = b.steps_replayed
    p.cycle(1, 125)
    assert b.syncs_applied == 2 and b.sync_step == 117 and b.steps_replayed - replayed == 7
    assert b.snapshots_stale == 0
    assert b.drift_last_deg is not None     # how far its elevator at 117 was from A's, before the sync
    for k in range(122, 126):
        p.cycle(0, k)
    assert p.state(0) == p.state(1)
    assert p.commands[1] == [] and p.links[1].role.withheld == 126 and len(p.commands[0]) == 126


def test_a_snapshot_older_than_the_replay_ring_is_refused_as_stale(pair):
    """Lane B has run more than RING_STEPS ticks past the snapshot's step when it arrives: it cannot
    replay them, so it keeps its own state (counted)."""
    p = pair
    for k in range(0, 117 + RING_STEPS + 10):
        p.cycle(1, k)
    for k in range(0, 122):                 # A's snapshots of 17 and 117 arrive together: the newest counts
        p.cycle(0, k)
    p.cycle(1, 117 + RING_STEPS + 10)
    b = p.lanes[1]
    assert b.snapshots_stale == 1 and b.syncs_applied == 0 and b.sync_step == NO_SYNC


def test_a_snapshot_of_another_layout_is_refused(pair):
    p = pair
    p.both(range(0, 22))
    a, b = p.lanes
    a.ccdl.send_state(21, a.layout.crc ^ 1, a.layout.pack(p.nodes[0].fc.state()))   # another configuration's
    assert _readable(b.ccdl.ep.fileno())
    p.cycle(1, 22)
    assert b.snapshots_stale == 1 and b.syncs_applied == 1 and b.sync_step == XCH_OFFSET   # only the genuine one


def test_a_lane_commands_only_while_the_plant_says_it_is_active_and_the_sync_follows_the_role(pair):
    p = pair
    p.both(range(0, 20))
    p.flags = PLANT_LANE_B_ACTIVE            # the plant makes lane B the active one from sample 20
    p.both(range(20, 122))
    p.cycle(0, 122)
    a, b = p.lanes
    assert p.links[1].role.active and not p.links[0].role.active
    assert p.commands[1] == list(range(20, 122)) and p.commands[0] == list(range(0, 20))
    assert p.links[0].role.withheld == 103 and p.links[1].role.withheld == 20
    assert p.links[0].role.summary()["role_changes"] == [{"step": 20, "role": "standby"}]
    # A's snapshot of 17 was not sent (A was no longer the active lane at 21); B sends its state of 117
    # at 121 and A, the standby, applies it; a snapshot reaching the active lane is ignored
    assert a.ccdl.snapshots_sent == 0
    assert a.syncs_applied == 1 and a.sync_step == 117 and b.ccdl.snapshots_sent == 1
    a.ccdl.send_state(119, a.layout.crc, a.layout.pack(p.nodes[0].fc.state()))
    assert _readable(b.ccdl.ep.fileno())
    p.cycle(1, 122)
    assert b.snapshots_ignored == 1


def test_an_active_lane_in_safe_mode_sends_no_state(pair):
    p = pair
    p.both(range(0, 100))
    p.nodes[0].fc.enter_safe_mode()         # e.g. its samples stopped: it holds, and has nothing to teach
    for k in range(100, 120):
        p.cycle(0, k, deliver=False)
    a = p.lanes[0]
    assert a.snapshots_withheld == 1 and a.ccdl.snapshots_sent == 1   # 17 went out, 117 did not


def test_lockstep_lanes_compare_their_states_and_never_apply_them():
    p = Pair(realtime=False)
    try:
        p.both(range(0, 330))
        b = p.lanes[1]
        assert b.compared == 4 and b.identical == 4 and b.syncs_applied == 0   # steps 17, 117, 217, 317
        assert p.state(0) == p.state(1)
    finally:
        p.close()


def test_the_snapshot_is_taken_in_one_slot_and_sent_in_another(pair):
    """The cross_channel task takes the snapshot (tick 17 of every 100), cross_channel_send sends it 4
    ticks later: neither slot holds both (docs/standby.md); the state sent is the one of step 17."""
    p = pair
    a, b = p.lanes
    p.both(range(0, XCH_OFFSET + 1))
    assert a._snapshot is not None and a._snapshot[0] == XCH_OFFSET and a.ccdl.snapshots_sent == 0
    p.both(range(XCH_OFFSET + 1, XCH_SEND_OFFSET))
    assert a.ccdl.snapshots_sent == 0
    p.both([XCH_SEND_OFFSET])
    assert a._snapshot is None and a.ccdl.snapshots_sent == 1 and b.sync_step == XCH_OFFSET
