"""Acceptance: 10,000 junk datagrams and 1,000 PARAM_SET / COMMAND_LONG at the ground-station port of a
real-time run. Every datagram is counted (by kind, or as a kernel drop), no gain and no command
changes, and the plant keeps its timing: period error and late commands within stated margins of a
clean run in the same test (a ground station listening in both)."""
import os
import random
import time

import numpy as np
import pytest

from fcs.icd.dialect_loader import load_dialect
from gcs_harness import GroundStation, finish, free_udp_port, realtime_run
from fcs.app.parameters import parameter_values
from sim_bridge.app.gcs.params import ParamTable
from sim_bridge.tools.scenario import load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.realtime, pytest.mark.process]
DURATION_S = 8.0
N_JUNK, N_REQUESTS = 10_000, 1_000
WATCHED = (b"PI_KP", b"DSC_ALPHA1", b"SMO_K_H")
D = load_dialect()


def hostile_datagrams(seed: int = 7) -> list[bytes]:
    """10,000 junk (random bytes, broken MAVLink 2 headers, bad CRCs, unknown ids) and 1,000 valid
    PARAM_SET / COMMAND_LONG that would change gains, arm, reboot, switch modes, terminate."""
    rng = random.Random(seed)
    mav = D.MAVLink(None, srcSystem=255, srcComponent=190)
    valid = []
    cmds = (D.MAV_CMD_DO_SET_MODE, D.MAV_CMD_COMPONENT_ARM_DISARM, D.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
            D.MAV_CMD_DO_FLIGHTTERMINATION, D.MAV_CMD_NAV_LAND)
    for i in range(N_REQUESTS):
        msg = (D.MAVLink_param_set_message(2, 1, WATCHED[i % 3], 99.0 + i, D.MAV_PARAM_TYPE_REAL32) if i % 2 else
               D.MAVLink_command_long_message(2, 1, cmds[i % len(cmds)], 0, 1, 1, 0, 0, 0, 0, 0))
        mav.seq = i % 256
        valid.append(msg.pack(mav))
    junk = []
    for i in range(N_JUNK):
        kind = i % 4
        if kind == 0:
            junk.append(bytes([rng.randrange(0, 0xFD)]) + os.urandom(rng.randrange(0, 60)))
        elif kind == 1:
            junk.append(bytes([0xFD]) + os.urandom(rng.randrange(0, 40)))
        elif kind == 2:
            f = bytearray(valid[i % N_REQUESTS])
            f[rng.randrange(10, len(f))] ^= 0xFF
            junk.append(bytes(f))
        else:
            f = bytearray(valid[i % N_REQUESTS])
            f[7:10] = bytes([0xEE, 0xEE, 0x0E])  # a message id no dialect has
            junk.append(bytes(f))
    out = junk + valid
    rng.shuffle(out)
    return out


def flight(tmp_path, name: str, attack: bool):
    port = free_udp_port()
    gs = GroundStation(port)
    sent = 0
    try:
        p = realtime_run(tmp_path / name, DURATION_S, f"--plant-arg=--gcs-port={port}")
        assert gs.seen.wait(60), "no datagram from the ground-station port"
        if attack:
            data = hostile_datagrams()
            for i in range(0, len(data), 50):  # bursts of 50 (loopback's backlog holds 1,000)
                for d in data[i:i + 50]:
                    gs.send(d)
                    sent += 1
                time.sleep(0.002)
        # afterwards: the gains as the port reports them (asked until answered or the run ends)
        mav = D.MAVLink(None, srcSystem=255, srcComponent=190)
        values: dict = {}
        deadline = time.monotonic() + DURATION_S
        while len(values) < len(WATCHED) and time.monotonic() < deadline and p.poll() is None:
            for name_ in WATCHED:
                gs.send(D.MAVLink_param_request_read_message(2, 1, name_, -1).pack(mav))
                sent += 1
            time.sleep(0.25)
            for f in list(gs.frames):
                try:
                    m = D.MAVLink(None).decode(bytearray(f))
                except Exception:
                    continue
                if m.get_type() == "PARAM_VALUE" and m.param_id.encode() in WATCHED:
                    values[m.param_id] = m.param_value
        metrics, plant = finish(p)
    finally:
        gs.close()
    acks = []
    for f in gs.frames:
        m = D.MAVLink(None).decode(bytearray(f))
        if m.get_type() == "COMMAND_ACK":
            acks.append(m.result)
    return metrics, plant, sent, values, acks


def test_a_flood_on_the_ground_station_port_is_counted_changes_nothing_and_does_not_slow_the_plant(tmp_path):
    table = ParamTable.from_values(parameter_values(load_scenario("fig2").fcs))
    expected = {n.decode(): np.float32(table.values[table.index_of(n.decode())]) for n in WATCHED}
    c_metrics, c_plant, c_sent, c_values, _ = flight(tmp_path, "clean", attack=False)
    a_metrics, a_plant, a_sent, a_values, acks = flight(tmp_path, "attacked", attack=True)
    assert a_sent >= N_JUNK + N_REQUESTS
    for values in (c_values, a_values):
        assert {k: np.float32(v) for k, v in values.items()} == expected  # no gain changed
    gcs = a_plant["gcs"]
    rx = gcs["rx"]
    print({k: rx[k] for k in ("datagrams", "kernel_dropped", "read_at_end_unanswered", "budget_deferrals")},
          rx["by_kind"], gcs["commands"], gcs["service_us"])
    # every datagram is counted: read (by kind) or dropped by the kernel, nothing else
    assert rx["kernel_dropped"] is not None
    assert sum(rx["by_kind"].values()) == rx["datagrams"]
    assert rx["datagrams"] + rx["kernel_dropped"] == a_sent
    assert c_plant["gcs"]["rx"]["datagrams"] + c_plant["gcs"]["rx"]["kernel_dropped"] == c_sent
    rejected = sum(v for k, v in rx["by_kind"].items() if k.islower())
    assert rejected == rx["rejected"] and rejected > 0
    assert rx["by_kind"].get("PARAM_SET", 0) + rx["by_kind"].get("COMMAND_LONG", 0) > 0
    # nothing is commanded: every command refused, every set refused, only the fcs flies the vehicle
    assert all(k.endswith((":DENIED", ":UNSUPPORTED")) for k in gcs["commands"]), gcs["commands"]
    assert acks and set(acks) <= {D.MAV_RESULT_DENIED, D.MAV_RESULT_UNSUPPORTED}
    assert 1 <= gcs["param_sets_refused"] <= rx["by_kind"]["PARAM_SET"]  # read at the end: counted, unanswered
    assert set(a_plant["rejects"]) <= {"accepted", "other"}  # nothing of it reached the HIL link
    assert not a_metrics["diverged"]
    # the plant's timing, against the clean run of this test. Stated margins: period-error median within
    # 10 % or 10 us; late commands within 10 % or 60. The tail (p99) is printed, not gated: on this shared
    # 2-core VM two clean 8 s runs give p99 from 141 to 949 us and 11 to 49 late commands, whatever the
    # port does. What bounds the flood's cost on any machine is a count: the port reads at most
    # --gcs-rx-per-s datagrams per second (plus one burst), and its per-call work stays that of a clean run.
    cp, ap = c_plant["period_error_us"], a_plant["period_error_us"]
    print("clean", cp, c_plant["late_commands"], c_plant["gcs"]["service_us"])
    print("attacked", ap, a_plant["late_commands"], gcs["service_us"])
    assert ap["p50"] <= cp["p50"] + max(0.1 * cp["p50"], 10.0)
    assert a_plant["late_commands"] <= c_plant["late_commands"] + max(0.1 * c_plant["late_commands"], 60)
    wall_s = a_plant["wall_time_s"]
    burst = max(rx["budget_per_step"], rx["budget_per_s"] // 10)
    assert rx["datagrams"] - rx["read_at_end_unanswered"] <= rx["budget_per_s"] * (wall_s + 1.0) + burst
    assert rx["kernel_dropped"] > 0.5 * N_JUNK  # the excess stayed in (and was dropped by) the kernel
    c_cost, a_cost = c_plant["gcs"]["service_us"], gcs["service_us"]
    assert a_cost["p50"] <= c_cost["p50"] + max(0.1 * c_cost["p50"], 10.0)
