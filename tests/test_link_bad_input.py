"""Bad input on either socket is rejected and counted by reason; the process keeps running and
none of it reaches the controller or the plant state (issue: the HIL link)."""
import json
import socket
import time

import numpy as np

from fcs.law.flight_computer import FlightComputer
from fcs.law.records import PLANT_END_OF_RUN, ActuatorCommand, SensorSample
from fcs.icd import reasons as R
from fcs.icd.codec import plant_codec
from fcs.icd.endpoint import UdpEndpoint
from fcs.icd.key_file import generate_key_file, load_key_file
from fcs.icd.wire_units import quantise_sensor
from fcs.law.mission import load_mission
from hostile import CONTENT_KINDS, PLANT_KINDS, Hostile, trim_sample
from hsv_harness import assert_same_history, attacked_lockstep_run, wait_for_file
from sim_bridge.tools.cli.process_pair import ChildProcess
from sim_bridge.tools.scenario import scenario_path


def test_plant_socket_rejects_hostile_datagrams_by_reason_and_the_run_is_unchanged(tmp_path):
    sent = {}

    def attack(run, key, send):
        h = Hostile(key, to_plant=True)
        for kind in PLANT_KINDS + CONTENT_KINDS:
            for _ in range(50):
                send(h.make(kind))
            sent[kind] = 50

    m, attacked, clean = attacked_lockstep_run(tmp_path, 20, attack)
    assert_same_history(clean, attacked)
    rejects = m["plant_rejects"]
    print("plant rejects:", rejects)
    for kind, n in sent.items():
        assert rejects.get(kind, 0) == n, (kind, rejects)
    summary = json.loads((tmp_path / "attacked" / "plant_summary.json").read_text())
    assert summary["exit_reason"] == "done"


class FakePlant:
    """A real peer for the fcs process: the plant side of the protocol, driven by the test."""

    def __init__(self, key: bytes) -> None:
        self.ep = UdpEndpoint(0)
        self.enc, self.rx = plant_codec(key)
        self.cmd = ActuatorCommand()

    def wait_hello(self, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            n = self.ep.recv_wait(0.1)
            if n >= 0 and R.is_authentic(self.rx.decode(self.ep.rx_buf, n, self.cmd)):
                self.ep.adopt_source()
                return
        raise AssertionError("the fcs never said hello")

    def exchange(self, s: SensorSample, timeout_s: float = 5.0) -> ActuatorCommand:
        self.ep.send(self.enc.encode_sensor(s))
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            n = self.ep.recv_wait(0.05)
            if n >= 0 and self.rx.decode(self.ep.rx_buf, n, self.cmd) == R.ACCEPTED and self.cmd.step == s.step:
                c = ActuatorCommand()
                c.copy_from(self.cmd)
                return c
        raise AssertionError(f"no command for step {s.step}; plant-side decode counts {R.counts_by_name(self.rx.counts)}")


def test_fcs_socket_rejects_hostile_datagrams_and_the_controller_never_sees_them(tmp_path):
    key_path = generate_key_file(tmp_path / "k.key")
    key = load_key_file(key_path)
    plant = FakePlant(key)
    path = str(scenario_path("fig2"))
    fcs = ChildProcess("fcs", [__import__("sys").executable, "-m", "fcs.app.main", "--scenario", path,
                               "--mode", "lockstep", "--key-file", str(key_path), "--plant-port", str(plant.ep.port),
                               "--run-dir", str(tmp_path), "--duration", "0.2", "--ready-file",
                               str(tmp_path / "fcs.ready")], tmp_path / "fcs.log")
    try:
        fcs_port = wait_for_file(tmp_path / "fcs.ready")["port"]
        plant.wait_hello()
        h = Hostile(key, to_plant=False, seed=3)
        ref = FlightComputer(load_mission(path, 0.2).fcs, load_mission(path, 0.2).schedule)
        seen = SensorSample()
        kinds = PLANT_KINDS + CONTENT_KINDS + ("stale_step",)
        sent = {k: 0 for k in kinds}
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as foreign:
            for k in range(200):
                s = trim_sample(k)
                s.h_ft += 0.5 * k  # something for the controller to act on
                if k >= 5:  # hostile datagrams from the plant's own address, between genuine samples
                    kind = kinds[k % len(kinds)]
                    plant.ep.send(h.make(kind, step=k))
                    sent[kind] += 1
                    foreign.sendto(h.make("not_mavlink"), ("127.0.0.1", fcs_port))
                got = plant.exchange(s)
                quantise_sensor(s, seen)
                want = ref.step(seen, k)
                assert (got.elevator_rad, got.throttle) == (np.float32(want.elevator_rad), np.float32(want.throttle)), k
            end = trim_sample(200)
            end.plant_flags = PLANT_END_OF_RUN
            plant.ep.send(plant.enc.encode_sensor(end))
        assert fcs.proc.wait(30) == 0
    finally:
        fcs.stop()
        plant.ep.close()
    summary = json.loads((tmp_path / "fcs_summary.json").read_text())
    rejects = summary["link_rejects"]
    print("fcs rejects:", rejects)
    for kind, n in sent.items():
        assert rejects.get(kind, 0) == n, (kind, rejects)
    assert rejects["foreign_source"] == 195
    assert summary["last_step"] == 199
