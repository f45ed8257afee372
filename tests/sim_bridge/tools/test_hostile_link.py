"""Hostile input at both ends of the HIL link during real runs: forged commands, every kind of bad
datagram by reason, then a 100,000-datagram fuzz; every datagram is counted by reason, none reaches
the controller or the vehicle, and the histories stay identical to clean runs (lockstep)."""
import json
import math
import os
import random
import socket
import sys
import time

import numpy as np
import pytest

from fake_plant import FakePlant
from fcs.icd.key_file import generate_key_file, load_key_file
from fcs.icd.tlog_writer import TS_LEN
from fcs.icd.wire_units import quantise_sensor
from fcs.law.flight_computer import FlightComputer
from fcs.law.mission import load_mission
from fcs.law.records import PLANT_END_OF_RUN, SensorSample
from hostile import CONTENT_KINDS, PLANT_KINDS, Hostile, trim_sample
from hsv_harness import assert_same_history, attacked_lockstep_run, wait_for_file
from sim_bridge.plant.scenario import scenario_path
from fcs.runtime.process.child import ChildProcess

pytestmark = [pytest.mark.process, pytest.mark.slow]
LEGIT = ("accepted", "other", "duplicate", "stale_step")  # what a correct peer's own traffic produces

ACTUATOR_ID = 51901


def _frames_in_tlog(path, msgid: int) -> list[bytes]:
    """Signed frames of one message id captured in a .tlog (what a sniffer on the link sees)."""
    data = path.read_bytes()
    out, i = [], 0
    while i + TS_LEN + 12 <= len(data):
        j = i + TS_LEN
        plen, flags = data[j + 1], data[j + 2]
        n = 12 + plen + (13 if flags & 1 else 0)
        frame = data[j:j + n]
        if len(frame) < n:
            break
        if int.from_bytes(frame[7:10], "little") == msgid:
            out.append(frame)
        i = j + n
    return out


def test_forged_commands_are_all_rejected_and_the_history_is_unchanged(tmp_path):
    sent = {"unsigned": 0, "bad_signature": 0, "replay": 0}

    def attack(run, key, send):
        h = Hostile(key, to_plant=True)
        deadline = time.monotonic() + 30
        captured = []
        while len(captured) < 400 and time.monotonic() < deadline:
            time.sleep(0.05)
            if (run / "traffic.tlog").exists():
                captured = _frames_in_tlog(run / "traffic.tlog", ACTUATOR_ID)
        assert len(captured) >= 400, "could not capture signed commands from the link"
        for i in range(1000):
            kind = ("unsigned", "bad_signature", "replay")[i % 3]
            send(captured[i % len(captured)] if kind == "replay" else h.make(kind, step=10**6 + i))
            sent[kind] += 1
            if i % 100 == 99:
                time.sleep(0.004)  # within the socket's buffer (about 300 datagrams): each one is judged

    m, attacked, clean = attacked_lockstep_run(tmp_path, 30, attack)
    assert_same_history(clean, attacked)
    print("forged:", sent, "plant rejects:", m["plant_rejects"])
    # each one judged and refused by its kind, or dropped by the kernel (a full queue if the plant is starved
    # of CPU: the pacing is a guess at its speed, so a margin: at most 1/4 dropped)
    drops = json.loads((tmp_path / "attacked" / "plant_summary.json").read_text())["socket"]["kernel_drops"]
    for kind, n in sent.items():
        assert m["plant_rejects"].get(kind, 0) <= n, (kind, m["plant_rejects"])
    assert sum(m["plant_rejects"].get(k, 0) for k in sent) + drops == sum(sent.values()) and drops <= 250


@pytest.mark.process
def test_forged_commands_claiming_the_standbys_ids_are_refused_and_the_standby_never_commands(tmp_path):
    """A redundant pair in lockstep (`--standby`): commands that claim lane B's ids (system 3) but are
    unsigned or signed with another key are refused by kind like any forged command; the standby,
    healthy primary, sends no command of its own and no switch-over happens; the history is a clean
    run's."""
    from fcs.icd.codec import STANDBY_SYSTEM_ID
    from hsv_harness import wait_for_step
    sent = {"unsigned": 0, "bad_signature": 0}

    def attack(run, key, send):
        wait_for_step(run, 500)                     # both lanes flying
        h = Hostile(key, to_plant=True, seed=3, sys_id=STANDBY_SYSTEM_ID)
        for i in range(600):
            kind = ("unsigned", "bad_signature")[i % 2]
            send(h.make(kind, step=10**6 + i))
            sent[kind] += 1
            if i % 100 == 99:
                time.sleep(0.004)                   # within the socket's buffer: each one is judged

    m, attacked, clean = attacked_lockstep_run(tmp_path, 5, attack, ("--standby",))
    assert_same_history(clean, attacked)
    run = tmp_path / "attacked"
    plant = json.loads((run / "plant_summary.json").read_text())
    drops = plant["socket"]["kernel_drops"]
    rejects = m["plant_rejects"]
    lanes = plant["lanes"]
    fcs_b = json.loads((run / "fcs_b_summary.json").read_text())
    print(f"sent {sent}; plant rejects {rejects}; kernel drops {drops}; lanes {lanes}; "
          f"lane B sent {fcs_b['commands_sent']} commands, withheld {fcs_b['role']}")
    assert rejects.get("accepted", 0) == 5000                            # lane A's commands, one a step
    assert sum(rejects.get(k, 0) for k in sent) + drops == sum(sent.values()) and drops <= 150
    assert lanes["rejects_by_lane"]["B"] == sent                          # judged by lane B's receiver
    assert lanes["switch_overs"] == 0 and fcs_b["commands_sent"] == 0
    assert lanes["commands_applied"]["B"] == 0 and lanes["commands_refused_not_active"]["B"] == 0


def _mutations(valid: list[bytes], insider: Hostile, rng: random.Random, n: int):
    """n hostile datagrams: bit flips and truncations of valid frames, signed NaN/absurd payloads,
    wrong system ids, other kinds of junk (all must be rejected)."""
    kinds = ("not_mavlink", "truncated", "bad_crc", "unknown_msgid", "unsigned", "bad_signature",
             "wrong_system", "non_finite", "out_of_range")
    pool = [insider.make(kinds[i % len(kinds)], step=10**6 + i) for i in range(3000)]
    for i in range(n):
        r = rng.random()
        if r < 0.4:
            f = bytearray(valid[rng.randrange(len(valid))])
            for _ in range(rng.randint(1, 4)):
                f[rng.randrange(len(f))] ^= 1 << rng.randrange(8)
            yield bytes(f)
        elif r < 0.55:
            f = valid[rng.randrange(len(valid))]
            yield f[: rng.randrange(0, len(f))]
        elif r < 0.6:
            yield os.urandom(rng.randrange(0, 300))
        else:
            yield pool[i % len(pool)]


def _counted(rejects: dict) -> int:
    return sum(v for k, v in rejects.items() if k not in LEGIT)


def test_hostile_datagrams_at_the_plant_socket_are_counted_and_change_nothing(tmp_path):
    """Each kind of bad datagram (50 each), then 100,000 fuzzed ones, at the plant's port."""
    sent = {"labelled": 0, "fuzz": 0}

    def attack(run, key, send):
        h = Hostile(key, to_plant=True, seed=11)
        for kind in PLANT_KINDS + CONTENT_KINDS:
            for _ in range(50):
                send(h.make(kind))
                sent["labelled"] += 1
            time.sleep(0.004)  # within the socket's buffer (about 300 datagrams): each one is judged
        valid, guard = h.spent_frames(20)
        send(guard)
        sent["fuzz"] += 1
        for k, d in enumerate(_mutations(valid, h, random.Random(5), 100_000)):
            send(d)
            sent["fuzz"] += 1
            if k % 100 == 99:
                time.sleep(0.004)  # keep within the socket's buffer: the kernel should drop few, if any

    # the fcs is paused during the attack: the run cannot end before the plant has seen all of it
    m, attacked, clean = attacked_lockstep_run(tmp_path, 12, attack, ("--plant-arg=--lockstep-timeout-s=60",),
                                               pause_fcs=True)
    summary = json.loads((tmp_path / "attacked" / "plant_summary.json").read_text())
    drops = summary["socket"]["kernel_drops"]  # this socket's own drop counter (SO_RXQ_OVFL, /proc/net/udp)
    assert_same_history(clean, attacked)
    rejects = m["plant_rejects"]
    print(f"sent {sent}; plant rejects {rejects}; kernel drops {drops}")
    assert rejects.get("decoder_fault", 0) == 0
    for kind in PLANT_KINDS + CONTENT_KINDS:
        assert rejects.get(kind, 0) >= 50, (kind, rejects)
    # every datagram is counted: judged by reason, or dropped by the kernel at this socket
    assert _counted(rejects) == sent["labelled"] + sent["fuzz"] - drops and drops <= 0.01 * sent["fuzz"]
    assert summary["exit_reason"] == "done"


def test_hostile_datagrams_at_the_fcs_socket_never_reach_the_controller(tmp_path):
    """Bad datagrams between genuine samples (from the plant's own address and a foreign one), then a
    100,000-datagram fuzz: every command equals a reference flight computer's, every datagram counted."""
    key_path = generate_key_file(tmp_path / "k.key")
    key = load_key_file(key_path)
    plant = FakePlant(key)
    path = str(scenario_path("fig2"))
    fcs = ChildProcess("fcs", [sys.executable, "-m", "fcs.app.main", "--scenario", path, "--mode", "lockstep",
                               "--key-file", str(key_path), "--plant-port", str(plant.ep.port), "--run-dir",
                               str(tmp_path), "--duration", "1", "--ready-file", str(tmp_path / "fcs.ready"),
                               "--idle-timeout-s", "60"], tmp_path / "fcs.log")
    sent = {"labelled": 0, "fuzz": 0}
    try:
        fcs_port = wait_for_file(tmp_path / "fcs.ready")["port"]
        plant.wait_hello()
        mission = load_mission(path, 1.0)
        ref = FlightComputer(mission.fcs, mission.schedule)
        h = Hostile(key, to_plant=False, seed=12)
        seen = SensorSample()
        kinds = PLANT_KINDS + CONTENT_KINDS + ("stale_step",)

        def exchange(k, timeout_s=5.0):
            s = trim_sample(k)
            s.h_ft += 2.0 * math.sin(k / 50.0)  # something for the controller to act on, smooth and bounded
            got = plant.exchange(s, timeout_s)
            quantise_sensor(s, seen)
            want = ref.step(seen, k)
            assert (got.elevator_rad, got.throttle) == (np.float32(want.elevator_rad), np.float32(want.throttle)), k

        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as foreign:
            for k in range(200):
                if k >= 5:  # from the plant's own address, between genuine samples
                    plant.ep.send(h.make(kinds[k % len(kinds)], step=k))
                    sent["labelled"] += 1
                    foreign.sendto(h.make("not_mavlink"), ("127.0.0.1", fcs_port))
                exchange(k)
        valid, guard = h.spent_frames(20)
        plant.ep.send(guard)
        sent["fuzz"] += 1
        for i, d in enumerate(_mutations(valid, h, random.Random(9), 100_000)):
            plant.ep.send(d)  # from the plant's own address: the fcs must decode and refuse each one
            sent["fuzz"] += 1
            if i % 100 == 99:
                time.sleep(0.004)
        exchange(200, timeout_s=120.0)  # bound only: the fcs first reads the 100,000 datagrams queued before it
        for k in range(201, 1000):  # the link works normally afterwards
            exchange(k)
        end = trim_sample(1000)
        end.plant_flags = PLANT_END_OF_RUN
        plant.ep.send(plant.enc.encode_sensor(end))
        assert fcs.proc.wait(60) == 0
    finally:
        fcs.stop()
        plant.ep.close()
    summary = json.loads((tmp_path / "fcs_summary.json").read_text())
    rejects = summary["link_rejects"]
    print(f"sent {sent}; fcs rejects {rejects}")
    assert rejects.get("decoder_fault", 0) == 0
    for kind in kinds:
        assert rejects.get(kind, 0) >= 195 // len(kinds), (kind, rejects)
    # the foreign source's datagrams never reach the process: the kernel's peer-only filter drops them,
    # counted in the socket's drop counter (with any drop of a full queue: the fuzz is paced to avoid those)
    drops = summary["socket"]["kernel_drops"]
    assert rejects.get("foreign_source", 0) == 0 and drops >= 195
    assert _counted(rejects) + rejects.get("stale_step", 0) + drops - 195 == sent["labelled"] + sent["fuzz"], rejects
    assert summary["last_step"] == 999
