"""Security and robustness of the HIL link: forged commands, fuzzing at both endpoints, faults in lockstep."""
import json
import math
import os
import random
import sys
import time

import numpy as np

from fcs.law.flight_computer import FlightComputer
from fcs.law.records import PLANT_END_OF_RUN, SensorSample
from fcs.icd import reasons as R
from fcs.icd.key_file import generate_key_file, load_key_file
from fcs.icd.tlog_writer import TS_LEN
from fcs.icd.wire_units import quantise_sensor
from fcs.law.mission import load_mission
from hostile import Hostile, trim_sample
from hsv_harness import assert_same_history, attacked_lockstep_run, hsv, load, wait_for_file
from sim_bridge.tools.cli.process_pair import ChildProcess
from sim_bridge.tools.scenario import scenario_path
from test_link_bad_input import FakePlant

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


def _udp_rcvbuf_errors() -> int:
    for line in open("/proc/net/snmp"):
        if line.startswith("Udp:") and "RcvbufErrors" not in line:
            return int(line.split()[5])
    return 0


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

    m, attacked, clean = attacked_lockstep_run(tmp_path, 30, attack)
    assert_same_history(clean, attacked)
    print("forged:", sent, "plant rejects:", m["plant_rejects"])
    for kind, n in sent.items():
        assert m["plant_rejects"].get(kind, 0) == n, (kind, m["plant_rejects"])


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


def test_fuzzing_the_plant_endpoint_with_100k_datagrams(tmp_path):
    counted = {"sent": 0, "seconds": 0.0}
    errors_before = _udp_rcvbuf_errors()

    def attack(run, key, send):
        t0 = time.monotonic()
        insider = Hostile(key, to_plant=True, seed=11)
        valid, guard = insider.spent_frames(20)
        send(guard)
        counted["sent"] += 1
        for k, d in enumerate(_mutations(valid, insider, random.Random(5), 100_000)):
            send(d)
            counted["sent"] += 1
            if k % 500 == 499:
                time.sleep(0.004)  # keep under the socket buffer: the kernel must not drop any
        counted["seconds"] = time.monotonic() - t0

    m, fuzzed, clean = attacked_lockstep_run(tmp_path, 12, attack, ("--plant-arg=--lockstep-timeout-s=30",))
    drops = _udp_rcvbuf_errors() - errors_before
    assert_same_history(clean, fuzzed)
    rejects = {k: v for k, v in m["plant_rejects"].items() if k not in ("accepted", "other")}
    n_sent = counted["sent"]
    print(f"{n_sent} datagrams in {counted['seconds']:.1f} s; plant rejects {rejects}; kernel drops {drops}")
    assert rejects.get("decoder_fault", 0) == 0
    assert sum(rejects.values()) == n_sent - drops and drops == 0


def test_fuzzing_the_fcs_endpoint_with_100k_datagrams_then_the_link_still_works(tmp_path):
    key_path = generate_key_file(tmp_path / "k.key")
    key = load_key_file(key_path)
    plant = FakePlant(key)
    path = str(scenario_path("fig2"))
    fcs = ChildProcess("fcs", [sys.executable, "-m", "fcs.app.main", "--scenario", path, "--mode", "lockstep",
                               "--key-file", str(key_path), "--plant-port", str(plant.ep.port), "--run-dir",
                               str(tmp_path), "--duration", "1", "--ready-file", str(tmp_path / "fcs.ready"),
                               "--idle-timeout-s", "60"], tmp_path / "fcs.log")
    try:
        wait_for_file(tmp_path / "fcs.ready")
        plant.wait_hello()
        mission = load_mission(path, 1.0)
        ref = FlightComputer(mission.fcs, mission.schedule)
        insider = Hostile(key, to_plant=False, seed=12)
        valid, guard = insider.spent_frames(20)
        seen = SensorSample()

        def exchange(k):
            s = trim_sample(k)
            s.h_ft += 2.0 * math.sin(k / 50.0)  # something for the controller to act on, bounded
            got = plant.exchange(s)
            quantise_sensor(s, seen)
            want = ref.step(seen, k)
            assert (got.elevator_rad, got.throttle) == (np.float32(want.elevator_rad), np.float32(want.throttle))

        for k in range(100):
            exchange(k)
        rng = random.Random(9)
        plant.ep.send(guard)
        n_sent = 1
        t0 = time.monotonic()
        for i, d in enumerate(_mutations(valid, insider, rng, 100_000)):
            plant.ep.send(d)  # from the plant's own address: the fcs must decode and refuse each one
            n_sent += 1
            if i % 500 == 499:
                time.sleep(0.004)
        fuzz_s = time.monotonic() - t0
        for k in range(100, 1000):  # the link works normally afterwards
            exchange(k)
        end = trim_sample(1000)
        end.plant_flags = PLANT_END_OF_RUN
        plant.ep.send(plant.enc.encode_sensor(end))
        assert fcs.proc.wait(60) == 0
    finally:
        fcs.stop()
        plant.ep.close()
    summary = json.loads((tmp_path / "fcs_summary.json").read_text())
    rejects = {k: v for k, v in summary["link_rejects"].items() if k not in ("accepted", "other")}
    print(f"{n_sent} datagrams in {fuzz_s:.1f} s; fcs rejects {rejects}")
    assert rejects.get("decoder_fault", 0) == 0
    assert sum(rejects.values()) == n_sent
    assert summary["last_step"] == 999


def test_lockstep_through_the_fault_proxy_with_loss_duplication_and_reordering(tmp_path):
    hsv("run", "--scenario", "fig6", "--mode", "lockstep", "--duration", "4", "--out", str(tmp_path / "clean"),
        "--no-plots", "--telemetry", "off")
    hsv("run", "--scenario", "fig6", "--mode", "lockstep", "--duration", "4", "--out", str(tmp_path / "faulty"),
        "--no-plots", "--telemetry", "off", "--faults", "loss=0.05,dup=0.02,reorder=0.05,seed=4")
    _, clean = load(tmp_path / "clean")
    m, faulty = load(tmp_path / "faulty")
    assert_same_history(clean, faulty)
    up, down = m["fault_proxy"]["up"], m["fault_proxy"]["down"]
    assert up["reordered"] > 20 and down["reordered"] > 20
    print("resends", m["resends"], "proxy up", up, "down", down)
    assert R.REASON_NAMES  # the reasons module is the vocabulary of the counts above
