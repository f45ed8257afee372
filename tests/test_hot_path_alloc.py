"""The flight computer's 1 kHz hot path does not allocate: tracemalloc over 10,000 real cycles.

The cycle is the fcs process's own: a sensor datagram arrives on a real UDP socket, is decoded at
the MAVLink edge, the executive runs the control task (estimator + guidance + PI + DSC and its
networks, NN-form SMO in the loop), and the command datagram is encoded and sent.
"""
import argparse
import threading
import tracemalloc

from fcs.law.records import VALID_SMO
from fcs.icd.codec import plant_codec
from fcs.icd.endpoint import UdpEndpoint
from fcs.law.mission import load_mission
from fcs.app.fcs_app import FcsApp
from hostile import trim_sample
from sim_bridge.tools.scenario import scenario_path


def _opts(plant_port: int) -> argparse.Namespace:
    return argparse.Namespace(mode="lockstep", port=0, plant_port=plant_port, control_budget_us=300.0,
                              sensor_timeout_ms=20.0, idle_timeout_s=10.0, phase_us=250.0,
                              spin_margin_us=300.0, spin_wait_us=0.0, telemetry_rate=100,
                              estimator_budget_us=650.0)


def test_ten_thousand_real_cycles_do_not_grow_memory():
    key = bytes(range(32))
    plant = UdpEndpoint(0)
    enc, _ = plant_codec(key)
    mission = load_mission(scenario_path("fig6"), duration_s=20.0)
    app = FcsApp(mission, _opts(plant.port), key, print, threading.Event())
    plant.set_peer(app.ep.address)
    frames = []
    for k in range(12_000):  # pre-encoded so the plant side allocates nothing during the measurement
        s = trim_sample(k)
        s.valid = VALID_SMO
        s.h_ft += 0.01 * k
        frames.append(bytes(enc.encode_sensor(s)))

    def cycle(k: int) -> None:
        plant.send(frames[k])
        n = app.ep.recv_wait(1.0)
        assert app._handle(n) == 0
        app.exec.run_cycle(app.sample.step)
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
    print(f"10,000 cycles: net growth {growth} B, traced now {current} B, peak {peak} B")
    for d in diff[:5]:
        print("  ", d)
    assert app.commands_sent == 12_000
    assert growth < 4096, diff[:5]
    app.ep.close()
    plant.close()
