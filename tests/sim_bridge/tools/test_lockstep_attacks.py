"""Acceptance (issue 14), lockstep: a 2,000,000-datagram flood at the plant's port cannot livelock the run
(it completes, its history identical to a clean run's), and commands captured from a previous run that
used the same key file are all refused by a new run (0 accepted), also before the new flight computer
has spoken (the plant never adopts the replaying socket as its flight computer)."""
from __future__ import annotations

import json
import os
import socket
import stat
import sys
import time
from pathlib import Path

import pytest

from flooder import Flooder
from fcs.icd.key_file import generate_key_file
from fcs.icd.tlog_writer import TS_LEN
from hsv_harness import assert_same_history, hsv, hsv_running, load, wait_for_file
from sim_bridge.app.history import load_history
from sim_bridge.plant.scenario import scenario_path
from fcs.runtime.process.child import ChildProcess

pytestmark = [pytest.mark.process, pytest.mark.slow]
ACTUATOR_ID, HEARTBEAT_ID = 51901, 0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return not Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"


def test_a_2m_datagram_flood_at_the_plant_port_in_lockstep_completes_identical_to_a_clean_run(tmp_path):
    # 40 s of flight: under the flood lockstep runs at about 1x real time, and the flood (2,000,000 as fast as
    # the sender can: 10-21 s here, the longer with a core busy) must end while the plant's socket is open, or
    # its tail finds no port and cannot be counted by the plant (a 20 s run fell 53,198 short under load)
    args = ("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "40", "--no-plots", "--telemetry", "off")
    hsv(*args, "--out", str(tmp_path / "clean"), timeout=600)
    run = tmp_path / "flooded"
    with hsv_running(*args, "--out", str(run), run_dir=run) as (p, pids):
        flooder = Flooder(pids["plant_port"], 0, 2_000_000, 60.0, tmp_path)  # as fast as it can
        try:
            flood = flooder.wait(120)
        finally:
            flooder.kill()
        still_running = p.poll() is None and _alive(pids["plant"])   # the plant itself, not only hsv run
        out, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-2000:]
    m, flooded = load(run)
    _, clean = load(tmp_path / "clean")
    assert_same_history(clean, flooded)
    plant = json.loads((run / "plant_summary.json").read_text())
    sock = plant["socket"]
    read = sock["sources"].get(flood["source"], 0)
    print(f"flood {flood}: the plant read {read}, the kernel dropped {sock['kernel_drops']}; resends "
          f"{plant['resends']}, budget exhausted {sock['budget_exhausted']}; run still going at the flood's end: "
          f"{still_running}; speed {plant['x_realtime']}x")
    assert flood["sent"] == 2_000_000 and still_running
    assert abs(read + sock["kernel_drops"] - flood["sent"]) <= 0.01 * flood["sent"]


def _frames(path, msgids) -> list[bytes]:
    """Signed frames of these message ids captured in a .tlog (what a sniffer on the link saw)."""
    data, out, i = path.read_bytes(), [], 0
    while i + TS_LEN + 12 <= len(data):
        j = i + TS_LEN
        n = 12 + data[j + 1] + (13 if data[j + 2] & 1 else 0)
        frame = data[j:j + n]
        if int.from_bytes(frame[7:10], "little") in msgids and frame[5] == 1:  # sent by the fcs (system 1)
            out.append(frame)
        i = j + n
    return out


def _pair(key, run_dir, before_fcs=lambda port: None, during=lambda port: None):
    """A hand-started lockstep pair (the README's manual recipe) with `key`; returns (plant rc, fcs rc)."""
    scen = str(scenario_path("fig2"))
    common = ["--scenario", scen, "--mode", "lockstep", "--key-file", str(key), "--run-dir", str(run_dir),
              "--duration", "3"]
    run_dir.mkdir()
    plant = ChildProcess("plant", [sys.executable, "-m", "sim_bridge.app.main", *common, "--port", "0",
                                   "--ready-file", str(run_dir / "plant.ready")], run_dir / "plant.log")
    fcs = None
    try:
        port = wait_for_file(run_dir / "plant.ready")["port"]
        before_fcs(port)
        fcs = ChildProcess("fcs", [sys.executable, "-m", "fcs.app.main", *common, "--plant-port", str(port)],
                           run_dir / "fcs.log")
        during(port)
        return plant.proc.wait(300), fcs.proc.wait(60)
    finally:
        for c in (fcs, plant):
            if c is not None:
                c.stop()


def _rx_queue_bytes(port: int) -> int | None:
    """Bytes waiting in the receive queue of the UDP socket bound to 127.0.0.1:port (/proc/net/udp), or None."""
    local = f"0100007F:{port:04X}"
    with open("/proc/net/udp") as fh:
        for line in fh:
            f = line.split()
            if len(f) > 4 and f[1] == local:
                return int(f[4].split(":")[1], 16)
    return None


def _wait_until_read(port: int, bound_s: float = 2.0) -> None:
    """Wait (polling, bounded) until the plant has read every datagram queued at its port: an event, not a
    guess at how fast it reads; after the bound the replay goes on (what the kernel then drops is counted)."""
    deadline = time.monotonic() + bound_s
    while _rx_queue_bytes(port) and time.monotonic() < deadline:
        time.sleep(0.0005)


def test_commands_captured_from_a_previous_run_with_the_same_key_are_all_refused(tmp_path):
    (tmp_path / "keys").mkdir(mode=0o700)
    key = generate_key_file(tmp_path / "keys" / "link.key")  # `hsv keygen`: one key for hand-started runs
    assert _pair(key, tmp_path / "run1") == (0, 0)
    tlog = tmp_path / "run1" / "traffic.tlog"
    assert stat.S_IMODE(tlog.stat().st_mode) == 0o600  # hand-started too: no other user can capture from it
    captured = _frames(tlog, {ACTUATOR_ID, HEARTBEAT_ID})
    assert len(captured) > 3000
    sent = {"n": 0}

    def replay(port: int) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for k, f in enumerate(captured):
                s.sendto(f, ("127.0.0.1", port))
                sent["n"] += 1
                if k % 100 == 99:
                    _wait_until_read(port)  # paced by the plant's own reading: every one is read and judged

    # run 2: the replays come before the new flight computer speaks, and again while it flies
    assert _pair(key, tmp_path / "run2", before_fcs=replay, during=replay) == (0, 0)
    plant = json.loads((tmp_path / "run2" / "plant_summary.json").read_text())
    rejects = plant["rejects"]
    print(f"replayed {sent['n']} frames of run 1; run 2's plant: {rejects}, peer changes {plant['peer_changes']}, "
          f"kernel drops {plant['socket']['kernel_drops']}")
    assert plant["peer_changes"] == 0                        # never adopted the replaying socket
    assert rejects["accepted"] == 3000                       # its own flight computer's commands, one per step
    # every replayed frame judged a replay or dropped by the kernel; the replay is paced by the plant's receive
    # queue (not by a guess at its speed), so drops are rare: a margin, at least 3/4 of them judged
    drops = plant["socket"]["kernel_drops"]
    assert rejects["replay"] + drops == sent["n"] and drops <= 0.25 * sent["n"]
    assert_same_history(load_history(tmp_path / "run1" / "plant_history.npz"),
                        load_history(tmp_path / "run2" / "plant_history.npz"))
