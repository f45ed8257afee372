"""Floods at each port and a stopped flight computer (issue 14), real time, both processes.

Floods during a real-time fig2 run (from a process of their own, loopback), at the plant's port and,
separately, at the flight computer's port: 1,000,000 junk datagrams at 100,000/s (10 s), and a
2,000,000-datagram burst as fast as the flood process can send (4-10 s here). Each starts once the
flight computer has flown 1.5 s (its checkpoint says so).

Two tiers (docs/tests.md):
- `make test` (whatever the machine's load): the 1,000,000-datagram floods at 100,000/s at both ports,
  18 s flights: every datagram of the flood either read and counted (by source) or counted as a kernel
  drop of that socket, the sum within 1 % of what left the flood's socket, and the flood event. Counting
  does not depend on the CPU the processes get, so these hold under `make test-under-load` (the rate the
  flood process reaches does: 93,000/s with one core busy; printed here, gated in the acceptance tier).
- `make acceptance` (a machine without other work): the flight itself, judged, never skipped: against
  runs in the same session (module fixtures), for the 100,000/s flood (the issue's acceptance): no
  divergence, altitude within 50 ft of a clean run, and the control task's slips at most twice those
  of a baseline that carries the attacker's own CPU cost (the same flood at an unread socket of the
  test's: on this 2-core VM the flood process alone takes most of a core), plus a stated margin of 200
  (clean 20 s runs gave 66-199 slips within one hour here, with other work on the cores); for the
  burst (a whole core for 4-10 s): its counts, no divergence and no stall of the flight computer of
  1 s or more (the issue measured 3.4 s); its altitude and slips are printed. Under another process's
  load these flight figures are the machine's, not the flood's (README: 59 ft at load 7.8, a diverged
  burst run while the machine was overloaded): that is why they are acceptance figures, run where
  the machine is the flight's.

SIGSTOP of the flight computer for 1 s (`make test`): on SIGCONT it detects its stall, goes to safe mode
(an event in its recording), re-seeds from a fresh sample, and no command computed from what waited in
its socket is applied by the plant: every command the plant received after SIGCONT answers a sample sent
at most the sensor timeout (20 ms, + 5 ms margin) before SIGCONT, except at most one that a stop
between the fcs's last check and its send let out, which the plant refuses as stale (counted).
"""
from __future__ import annotations

import json
import os
import signal
import socket
import time

import numpy as np
import pytest

from flooder import Flooder
from sim_bridge.tools.telemetry.readback import read_rrd
from hsv_harness import RT_SCHED, hsv, hsv_running, load, wait_for_flight_step
from sim_bridge.tools.cli.tlog_reader import columns

pytestmark = [pytest.mark.process, pytest.mark.slow, pytest.mark.realtime]
DURATION_S = 20.0          # the judged flights (acceptance)
COUNTED_S = 18.0           # the counted ones: the flood (10 s from t = 1.5 s; at most 15 s if its sender is slow) ends inside
FLOODS = {"100k/s": (100_000, 1_000_000), "2M burst": (0, 2_000_000)}  # (rate [1/s], 0: as fast as it can; count)
FLOOD_FROM_STEP = 1500
SLIP_MARGIN = 200  # clean 20 s runs gave 66-199 slips within one hour on this shared VM (other work)
ALT_LIMIT_FT = 50.0
STALL_LIMIT_MS = 1000.0


def _summaries(run):
    return (json.loads((run / "plant_summary.json").read_text()), json.loads((run / "fcs_summary.json").read_text()))


def _run_args(run, duration=DURATION_S, telemetry="off"):
    return ("run", "--scenario", "fig2", "--mode", "realtime", "--duration", str(duration), "--out", str(run),
            "--no-plots", "--telemetry", telemetry, *RT_SCHED)


def _flood(port: int, kind: str, work_dir) -> dict:
    rate, count = FLOODS[kind]
    flooder = Flooder(port, rate, count, 15.0, work_dir)
    try:
        return flooder.wait(60)
    finally:
        flooder.kill()


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    run = tmp_path_factory.mktemp("clean") / "run"
    r = hsv(*_run_args(run), timeout=300, check=False)
    assert r.returncode == 0, f"the clean run (no flood) did not complete: {r.stderr[-2000:]}"
    m, hist = load(run)
    return m, hist, *_summaries(run)


@pytest.fixture(scope="module")
def attacker_cost(tmp_path_factory, clean):
    """A run while the 100,000/s flood goes to a socket nobody reads: (fcs slips, |dh| vs the clean run)."""
    work = tmp_path_factory.mktemp("attacker_cost")
    run = work / "run"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as unread:
        unread.bind(("127.0.0.1", 0))
        with hsv_running(*_run_args(run), run_dir=run) as (p, _):
            wait_for_flight_step(run, FLOOD_FROM_STEP)
            flood = _flood(unread.getsockname()[1], "100k/s", work)
            out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err[-2000:]
    slips = _summaries(run)[1]["executive"]["slips"]
    dh = _dh(load(run)[1], clean[1])
    print(f"baseline with the flood at an unread socket: sent {flood['sent']}; fcs slips {slips}; |dh| vs clean "
          f"{dh:.1f} ft; exit {p.returncode}")
    return slips, dh


def _dh(hist, clean_hist) -> float:
    n = min(len(clean_hist["h_ft"]), len(hist["h_ft"]))
    a, b = hist["h_ft"][:n], clean_hist["h_ft"][:n]
    ok = np.isfinite(a) & np.isfinite(b)  # a step a plant slip skipped has no recorded state
    assert n >= 0.99 * DURATION_S * 1000 and ok.mean() > 0.99
    return float(np.max(np.abs(a[ok] - b[ok])))


def _flooded(tmp_path, target: str, kind: str, duration: float = DURATION_S):
    run = tmp_path / "run"
    with hsv_running(*_run_args(run, duration), run_dir=run) as (p, pids):
        port = pids["plant_port"] if target == "plant" else json.loads((run / "fcs.ready").read_text())["port"]
        wait_for_flight_step(run, FLOOD_FROM_STEP)  # into the flight: fig2's altitude step is flown under the flood
        flood = _flood(port, kind, tmp_path)
        still_running = p.poll() is None
        out, err = p.communicate(timeout=300)
    assert p.returncode in (0, 3), err[-2000:]  # 3: diverged, judged by the acceptance tier
    m, hist = load(run)
    return m, hist, *_summaries(run), flood, p.returncode == 0 and still_running


def _counted(flooded, side: str, kind: str, full_rate: bool = False) -> None:
    """The load-independent checks: the flood's datagrams all sent, every one counted, the flood told; with
    full_rate, also at the issue's rate (the flood process's own CPU: it sent 93,000/s with one core busy)."""
    m, hist, plant, fcs, flood, completed = flooded  # completed: exit 0, and the whole flood hit the flight
    sock = (plant if side == "plant" else fcs)["socket"]
    read = sock["sources"].get(flood["source"], 0)
    counted = read + sock["kernel_drops"]
    rate = flood["sent"] / flood["elapsed_s"]
    print(f"{kind} flood at the {side}'s port: sent {flood['sent']} in {flood['elapsed_s']:.2f} s ({rate:.0f}/s); "
          f"read {read}, kernel drops {sock['kernel_drops']} (sum {counted}); budget exhausted "
          f"{sock['budget_exhausted']}; fcs slips {fcs['executive']['slips']}; longest fcs stall "
          f"{fcs['watchdog']['longest_stall_ms']} ms; safe-mode entries {fcs['safe_mode_entries']}; plant failsafe "
          f"{plant['failsafe']['hold_entries']} holds; flood episodes plant {plant['flood']} fcs {fcs['flood']}")
    rate_hz, count = FLOODS[kind]
    assert flood["sent"] >= 0.99 * count
    if full_rate:
        assert rate >= 0.95 * rate_hz  # the flood the issue asks for
    assert completed, "the run ended before the flood did, or failed"
    assert abs(counted - flood["sent"]) <= 0.01 * flood["sent"]
    assert (plant if side == "plant" else fcs)["flood"]["episodes"] >= 1  # the flood was seen and told


def _judged(clean, baseline, flooded, side: str, kind: str) -> None:
    """The flight under the flood, against the clean run and the attacker-cost baseline (module docstring)."""
    _counted(flooded, side, kind, full_rate=True)
    cm, ch, cplant, cfcs = clean
    base_slips, base_dh = baseline
    m, hist, plant, fcs, flood, completed = flooded
    dh = _dh(hist, ch)
    slips, c_slips = fcs["executive"]["slips"], cfcs["executive"]["slips"]
    stall_ms = fcs["watchdog"]["longest_stall_ms"]
    print(f"  judged: |dh| vs clean max {dh:.1f} ft (attacker-cost baseline {base_dh:.1f}); fcs slips {slips} "
          f"(clean {c_slips}, attacker-cost baseline {base_slips}); longest fcs stall {stall_ms} ms")
    assert not m["diverged"]
    if FLOODS[kind][0]:
        assert dh <= ALT_LIMIT_FT
        assert slips <= 2 * max(base_slips, c_slips) + SLIP_MARGIN
    else:  # the burst takes a whole core for 4-10 s: its altitude and slips are reported, not gated
        assert stall_ms < STALL_LIMIT_MS


# make test floods the flight computer's port; the plant's port: its lockstep 2M flood (test_lockstep_attacks)
# in make test, this real-time one in make acceptance (25 s of real time)
@pytest.mark.parametrize("side", [pytest.param("plant", marks=pytest.mark.acceptance), "fcs"])
def test_a_100k_per_s_flood_at_either_port_is_counted_datagram_by_datagram(tmp_path, side):
    _counted(_flooded(tmp_path, side, "100k/s", COUNTED_S), side, "100k/s")


@pytest.mark.acceptance
@pytest.mark.parametrize("kind", list(FLOODS))
def test_a_flood_at_the_plant_port_changes_nothing_and_every_datagram_is_counted(tmp_path, clean, attacker_cost, kind):
    _judged(clean, attacker_cost, _flooded(tmp_path, "plant", kind), "plant", kind)


@pytest.mark.acceptance
@pytest.mark.parametrize("kind", list(FLOODS))
def test_a_flood_at_the_fcs_port_changes_nothing_and_every_datagram_is_counted(tmp_path, clean, attacker_cost, kind):
    _judged(clean, attacker_cost, _flooded(tmp_path, "fcs", kind), "fcs", kind)


def test_a_stopped_flight_computer_goes_to_safe_mode_reseeds_and_sends_nothing_stale(tmp_path):
    run = tmp_path / "run"
    # 9 s: stopped at 3.5 s for 1 s, then at least 4 s of control after it
    with hsv_running(*_run_args(run, 9.0, telemetry="on"), "--keep-parts", run_dir=run) as (p, pids):
        wait_for_flight_step(run, 3500)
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
    texts = read_rrd(run / "fcs.rrd").entities["/events"].texts  # the part: kept by --keep-parts
    assert any("stalled for" in t for t in texts), texts
    log = (run / "fcs.log").read_text()
    assert "safe mode off, observer re-seeded" in log
    # every command the plant applied after SIGCONT answers a sample sent after (SIGCONT - 25 ms). The fcs's
    # check "is this cycle still current" comes just before the send: a stop between the two (tens of us)
    # lets one stale command out, and the plant refuses it as older than its failsafe timeout (counted)
    cmds = columns(run / "traffic.tlog", "HSV_ACTUATOR")
    ages_ms = [(t_cont_mono - st) / 1e6 for t, st in zip(cmds["tlog_time_us"], cmds["stamp_ns"]) if t * 1000 > t_cont_wall]
    assert len(ages_ms) > 1000  # control resumed
    stale = [a for a in ages_ms if a > plant["failsafe"]["timeout_ms"]]
    oldest_ms = max(a for a in ages_ms if a <= plant["failsafe"]["timeout_ms"])
    print(f"{len(ages_ms)} commands after SIGCONT; the oldest applied one answers a sample sent {oldest_ms:.1f} ms "
          f"before it; {len(stale)} older ones (the plant refused {plant['stale_commands_refused']} as stale)")
    assert len(stale) <= 1 and len(stale) <= plant["stale_commands_refused"]
    assert oldest_ms <= 20.0 + 5.0
    assert not plant["diverged"]
