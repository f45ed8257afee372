"""Acceptance (issue 14), real time, both processes: floods at each port and a stopped flight computer.

Floods: 1,000,000 junk datagrams at 100,000/s (10 s, from a process of their own, loopback) at the
plant's port and, separately, at the flight computer's port, during a real-time fig2 run. Against a
clean run in the same session (a module fixture): no divergence, altitude within 50 ft of the clean
run, the control task's slips at most twice the clean run's (plus a stated margin of 25: on this
shared 2-core VM two clean runs differ by tens of slips), and every datagram of the flood either read
and counted (by source) or counted as a kernel drop of that socket, the sum within 1 % of what left
the flood's socket.

SIGSTOP of the flight computer for 1 s: on SIGCONT it detects its stall, goes to safe mode (an event
in its recording), re-seeds from a fresh sample, and no command computed from what waited in its
socket reaches the plant: every command the plant received after SIGCONT answers a sample sent at
most the sensor timeout (20 ms, + 5 ms margin) before SIGCONT.
"""
from __future__ import annotations

import json
import os
import signal
import time

import numpy as np
import pytest

from flooder import Flooder
from fcs.runtime.telemetry.readback import read_rrd
from hsv_harness import hsv, hsv_running, load, wait_for_file
from sim_bridge.tools.cli.tlog_reader import columns

pytestmark = [pytest.mark.process, pytest.mark.slow, pytest.mark.realtime]
DURATION_S = 20.0
FLOOD_HZ, FLOOD_N = 100_000, 1_000_000
SLIP_MARGIN = 25
ALT_LIMIT_FT = 50.0


def _summaries(run):
    return (json.loads((run / "plant_summary.json").read_text()), json.loads((run / "fcs_summary.json").read_text()))


def _run_args(run, duration=DURATION_S, telemetry="off"):
    return ("run", "--scenario", "fig2", "--mode", "realtime", "--duration", str(duration), "--out", str(run),
            "--no-plots", "--telemetry", telemetry)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    run = tmp_path_factory.mktemp("clean") / "run"
    hsv(*_run_args(run), timeout=300)
    m, hist = load(run)
    return m, hist, *_summaries(run)


def _flooded(tmp_path, target: str):
    run = tmp_path / "run"
    with hsv_running(*_run_args(run), run_dir=run) as (p, pids):
        port = pids["plant_port"] if target == "plant" else json.loads((run / "fcs.ready").read_text())["port"]
        time.sleep(2.0)  # into the flight: the altitude step of fig2 is flown under the flood
        flooder = Flooder(port, FLOOD_HZ, FLOOD_N, 15.0, tmp_path)
        try:
            flood = flooder.wait(60)
        finally:
            flooder.kill()
        out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err[-2000:]
    m, hist = load(run)
    return m, hist, *_summaries(run), flood


def _compare(clean, flooded, side: str):
    cm, ch, cplant, cfcs = clean
    m, hist, plant, fcs, flood = flooded
    n = min(len(ch["h_ft"]), len(hist["h_ft"]))
    dh = float(np.max(np.abs(hist["h_ft"][:n] - ch["h_ft"][:n])))
    slips, c_slips = fcs["executive"]["slips"], cfcs["executive"]["slips"]
    sock = (plant if side == "plant" else fcs)["socket"]
    read = sock["sources"].get(flood["source"], 0)
    counted = read + sock["kernel_drops"]
    rate = flood["sent"] / flood["elapsed_s"]
    print(f"flood at the {side}'s port: sent {flood['sent']} in {flood['elapsed_s']:.2f} s ({rate:.0f}/s); "
          f"read {read}, kernel drops {sock['kernel_drops']} (sum {counted}); |dh| vs clean max {dh:.1f} ft; "
          f"fcs slips {slips} (clean {c_slips}); safe-mode entries {fcs['safe_mode_entries']} (clean "
          f"{cfcs['safe_mode_entries']}); plant failsafe {plant['failsafe']['hold_entries']} holds; "
          f"flood episodes plant {plant['flood']} fcs {fcs['flood']}")
    assert flood["sent"] >= 0.99 * FLOOD_N and rate >= 0.95 * FLOOD_HZ  # the flood the issue asks for
    assert not m["diverged"]
    assert dh <= ALT_LIMIT_FT
    assert slips <= 2 * c_slips + SLIP_MARGIN
    assert abs(counted - flood["sent"]) <= 0.01 * flood["sent"]
    assert (plant if side == "plant" else fcs)["flood"]["episodes"] >= 1  # the flood was seen and told


def test_a_flood_at_the_plant_port_changes_nothing_and_every_datagram_is_counted(tmp_path, clean):
    _compare(clean, _flooded(tmp_path, "plant"), "plant")


def test_a_flood_at_the_fcs_port_changes_nothing_and_every_datagram_is_counted(tmp_path, clean):
    _compare(clean, _flooded(tmp_path, "fcs"), "fcs")


def test_a_stopped_flight_computer_goes_to_safe_mode_reseeds_and_sends_nothing_stale(tmp_path):
    run = tmp_path / "run"
    with hsv_running(*_run_args(run, 12.0, telemetry="on"), run_dir=run) as (p, pids):
        time.sleep(4.0)
        os.kill(pids["fcs"], signal.SIGSTOP)
        t_stop_mono = time.monotonic_ns()
        time.sleep(1.0)
        os.kill(pids["fcs"], signal.SIGCONT)
        t_cont_mono, t_cont_wall = time.monotonic_ns(), time.time_ns()
        out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err[-2000:]
    plant, fcs = _summaries(run)
    w = fcs["watchdog"]
    print("watchdog", w, "safe mode", fcs["safe_mode_entries"], fcs["safe_mode_entry_after_ms"], "plant failsafe",
          plant["failsafe"], "stale commands refused", plant["stale_commands_refused"])
    assert w["stalls"] >= 1 and w["longest_stall_ms"] >= 0.95 * (t_cont_mono - t_stop_mono) / 1e6
    assert fcs["safe_mode_entries"] >= 1
    texts = read_rrd(run / "fcs.rrd").entities["/events"].texts
    assert any("stalled for" in t for t in texts), texts
    log = (run / "fcs.log").read_text()
    assert "safe mode off, observer re-seeded" in log
    # every command the plant received after SIGCONT answers a sample sent after (SIGCONT - 25 ms)
    cmds = columns(run / "traffic.tlog", "HSV_ACTUATOR")
    t_after = [(t, st, step) for t, st, step in zip(cmds["tlog_time_us"], cmds["stamp_ns"], cmds["step"])
               if t * 1000 > t_cont_wall]
    assert len(t_after) > 1000  # control resumed
    oldest_ms = (t_cont_mono - min(st for _, st, _ in t_after)) / 1e6
    print(f"{len(t_after)} commands after SIGCONT; the oldest answers a sample sent {oldest_ms:.1f} ms before it")
    assert oldest_ms <= 20.0 + 5.0
    assert not plant["diverged"]
