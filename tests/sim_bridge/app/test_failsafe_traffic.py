"""The plant's failsafe is fed by valid commands only: traffic that is not a fresh command for the vehicle
(authentic HEARTBEATs, TIMESYNCs and parameters from the flight computer's own address, replays,
duplicates, old steps, commands answering samples older than the failsafe timeout, junk) cannot keep
it away. The real plant node and link over UDP on 127.0.0.1, cycled at about 1 kHz by the test; the
assertions wait on the failsafe's state (bounded), never on the machine's speed."""
from __future__ import annotations

import os
import time

from fcs.icd.codec import fcs_codec
from fcs.icd.dialect_loader import load_dialect
from fcs.icd.endpoint import UdpEndpoint
from fcs.icd.standard import heartbeat, timesync_request
from fcs.runtime.executive.clock import MonotonicClock
from hostile import command
from sim_bridge.app.failsafe import HOLD, NORMAL, TRIM, CommandFailsafe
from sim_bridge.app.fcs_link import FcsLink
from sim_bridge.app.node import PlantNode
from sim_bridge.plant.scenario import load_plant_scenario

KEY = bytes(range(7, 39))
D = load_dialect()


def test_non_command_traffic_from_the_flight_computer_cannot_keep_the_failsafe_away():
    link = FcsLink(KEY, ("127.0.0.1", 0))
    fs = CommandFailsafe(timeout_ms=50.0, grace_ms=200.0)
    node = PlantNode(load_plant_scenario("fig2", 30.0), link, MonotonicClock(), features=("link",), failsafe=fs)
    fcs = UdpEndpoint(0, peer=link.ep.address)
    enc, _ = fcs_codec(KEY)
    try:
        fcs.send(enc.encode_message(heartbeat(D)))
        deadline = time.monotonic() + 5.0
        while not link.connected and time.monotonic() < deadline:
            link.drain()
        assert link.connected
        t0 = time.monotonic_ns()
        fs.arm(t0)
        node.cycle(0)
        fcs.send(enc.encode_command(command(0)))             # one valid command, then none
        valid = bytes(enc.encode_command(command(1)))
        fcs.send(valid)
        states, k, old_sent = [], 1, False
        deadline = time.monotonic() + 10.0
        while (fs.state != TRIM or not old_sent) and time.monotonic() < deadline:
            for frame in (bytes(enc.encode_message(heartbeat(D))),
                          bytes(enc.encode_message(timesync_request(D, 1))),
                          valid,                                      # a replay of a valid command
                          bytes(enc.encode_command(command(1))),     # the same step, freshly signed
                          bytes(enc.encode_command(command(0))),     # an older step
                          b"\x00" + os.urandom(39)):               # junk (never a MAVLink magic)
                fcs.send(frame)
            if node.k >= 60 and not old_sent:  # signed now, for a step long gone: answers a sample 58 steps old
                fcs.send(enc.encode_command(command(2)))
                old_sent = True
            node.cycle(k)
            states.append(fs.state)
            k += 1
            time.sleep(0.001)
        assert fs.state == TRIM, (fs.summary(), k)
        assert HOLD in states and states.index(HOLD) < states.index(TRIM)
        assert fs.entries[HOLD] == 1 and fs.entries[NORMAL] == 0  # never cleared by that traffic
        rejects = {n: v for n, v in link.summary()["rejects"].items() if v}
        assert rejects["replay"] >= 1 and rejects.get("duplicate", 0) >= 1 and rejects["stale_step"] >= 1
        assert rejects["not_mavlink"] >= 1 and rejects["other"] >= 2 and set(rejects) <= {
            "accepted", "other", "replay", "duplicate", "stale_step", "not_mavlink"}
        assert rejects["accepted"] == 3  # steps 0, 1 and the one for a step long gone
        assert node.stale_commands == 1 and node.held_step == 1  # accepted by the codec, refused by the plant
        # and a valid fresh command ends it at once
        fresh = node.k
        fcs.send(enc.encode_command(command(fresh)))
        deadline = time.monotonic() + 5.0
        while fs.state != NORMAL and time.monotonic() < deadline:
            node.cycle(k)
            k += 1
            time.sleep(0.001)
        assert fs.state == NORMAL and node.held_step == fresh
    finally:
        fcs.close()
        link.close()
