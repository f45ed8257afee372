"""The flight computer's 1 kHz hot path does not allocate: tracemalloc over 10,000 real cycles.

The cycle is the fcs process's own node: a sensor datagram arrives on a real UDP socket, is decoded at
the MAVLink edge, the executive runs the control task (estimator + guidance + PI + DSC and its
networks, NN-form SMO in the loop), and the command datagram is encoded and sent.
"""
import tracemalloc

import pytest

from fcs.app.main import build_node
from fcs.app.options import FcsOptions
from fcs.icd.codec import plant_codec
from fcs.icd.endpoint import UdpEndpoint
from fcs.law.mission import load_mission
from fcs.law.records import VALID_SMO
from hostile import trim_sample
from sim_bridge.plant.scenario import scenario_path


@pytest.mark.slow  # 10,000 real cycles under tracemalloc (about 9 s)
def test_ten_thousand_real_cycles_do_not_grow_memory():
    key = bytes(range(32))
    plant = UdpEndpoint(0)
    enc, _ = plant_codec(key)
    mission = load_mission(scenario_path("fig6"), duration_s=20.0)
    opts = FcsOptions(scenario="-", key_file="-", plant_port=plant.port, no_checkpoint=True)
    node, link = build_node(mission, opts, key, print, None)
    plant.set_peer(link.ep.address)
    frames = []
    for k in range(12_000):  # pre-encoded so the plant side allocates nothing during the measurement
        s = trim_sample(k)
        s.valid = VALID_SMO
        s.h_ft += 0.01 * k
        frames.append(bytes(enc.encode_sensor(s)))

    def cycle(k: int) -> None:
        plant.send(frames[k])
        n = link.ep.recv_wait(1.0)
        assert link.handle(n) == 0
        node.cycle(link.sample.step)
        while plant.recv_nowait() >= 0:
            pass

    for k in range(2000):  # warm up: caches, first-call allocations, numpy internals
        cycle(k)
    tracemalloc.start(1)
    try:
        before = tracemalloc.take_snapshot()
        for k in range(2000, 12_000):
            cycle(k)
        after = tracemalloc.take_snapshot()
        current, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    flt = [tracemalloc.Filter(False, tracemalloc.__file__)]
    diff = after.filter_traces(flt).compare_to(before.filter_traces(flt), "lineno")
    growth = sum(d.size_diff for d in diff)
    blocks = sum(d.count_diff for d in diff)
    print(f"10,000 cycles: net growth {growth} B in {blocks} blocks, traced now {current} B, peak {peak} B")
    for d in diff[:5]:
        print("  ", d)
    assert link.commands_sent == 12_000
    # what stays is the last value of each field the cycle writes (a few hundred small objects, the same
    # after 10 or 10,000 cycles); anything kept per cycle would be 10,000 blocks or more
    assert blocks < 300 and growth < 16_384, diff[:5]
    link.close()
    plant.close()
