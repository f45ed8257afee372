"""The flight computer on its own machine (issue 21), proved with two Linux network namespaces joined
by a veth pair: the workstation 10.200.0.1 (plant, fault proxy, viewer) and the board 10.200.0.2 (fcs),
each with its loopback and that veth only, no route to anything else (tests/support/netns.py). The
commands are docs/two-machines.md's, read from the page (tests/support/two_machines.py).

What goes over the wire is read from the kernel: a packet capture on the workstation's veth (every
frame's addresses), the interfaces' counters and Ip OutNoRoutes (a send to an address with no route).
Where the OS denies namespaces (not root, no CAP_NET_ADMIN) the tests skip with the reason.
"""
import json
import shlex
import sys
import time

import numpy as np
import pytest

from hsv_harness import assert_same_history
from netns import BOARD_ADDR, INTRUDER_ADDR, WORKSTATION_ADDR, Netns, unavailable_reason
from sim_bridge.app.history import load_history
from sim_bridge.tools.closed_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario
from two_machines import ROOT, Bench, docs_blocks, fly, load_json, wait_for

pytestmark = [pytest.mark.process, pytest.mark.slow]
PAIR = {f"{proto} {a}>{b}" for proto in ("udp", "tcp", "arp")
        for a, b in ((BOARD_ADDR, WORKSTATION_ADDR), (WORKSTATION_ADDR, BOARD_ADDR))}
SUPPORT = ROOT / "tests" / "support"


@pytest.fixture(scope="module")
def netns():
    reason = unavailable_reason()
    if reason:
        pytest.skip(reason)
    n = Netns()
    try:
        yield n
    finally:
        n.close()


@pytest.fixture
def bench(netns, tmp_path):
    b = Bench(netns, tmp_path)
    before = {ns: netns.counters(ns) for ns in (netns.ws, netns.board)}
    yield b
    for ns in (netns.ws, netns.board):      # nothing was ever sent where there is no route
        after = netns.counters(ns)
        assert after["Ip.OutNoRoutes"] == before[ns]["Ip.OutNoRoutes"], ns


class Capture:
    """tests/support/netns_capture.py on an interface of the workstation, for the duration of a block."""

    def __init__(self, netns, tmp_path, ifname: str, name: str = "capture") -> None:
        self.out, ready = tmp_path / f"{name}.json", tmp_path / f"{name}.ready"
        self.p = netns.start(netns.ws, [sys.executable, str(SUPPORT / "netns_capture.py"), ifname, str(self.out),
                                        str(ready)], log=tmp_path / f"{name}.log")
        wait_for(ready, self.p)

    def stop(self) -> dict:
        self.p.terminate()
        self.p.wait(10)
        return json.loads(self.out.read_text())


def _only_the_pair(cap: dict) -> None:
    assert set(cap["by_pair"]) <= PAIR, cap["by_pair"]
    assert cap["other"] == 0 and cap["max_udp_payload"] <= 1200, cap


def test_the_namespaces_have_their_veth_and_loopback_only_and_no_route_beyond_the_pair(netns):
    for ns, ifname, addr in ((netns.ws, netns.ws_if, WORKSTATION_ADDR), (netns.board, netns.board_if, BOARD_ADDR)):
        assert sorted(netns.interfaces(ns)) == sorted(["lo", ifname])
        assert netns.routes(ns) == [f"10.200.0.0/30 dev {ifname} proto kernel scope link src {addr}"]
        r = netns.exec(ns, "ip", "route", "get", "192.0.2.1")
        assert r.returncode != 0 and "unreachable" in r.stderr.lower(), r.stderr


def _start_viewer(bench, tmp_path):
    """The workstation's viewer (docs' `viewer` block), headless here: the same binary saving what it
    receives; its settings in a folder of this test's (the opt-out must not touch the machine's own)."""
    opt_out, viewer_line = docs_blocks()["viewer"]
    got = tmp_path / "viewer.rrd"
    env = {"XDG_CONFIG_HOME": str(tmp_path / "xdg"), "XDG_DATA_HOME": str(tmp_path / "xdg")}
    assert bench.ns.exec(bench.ns.ws, "env", *[f"{k}={v}" for k, v in env.items()],
                         *shlex.split(f"{ROOT}/.venv/bin/{opt_out}")).returncode == 0
    viewer = bench.start_ws(f"{ROOT}/.venv/bin/{viewer_line} --save {got}", "viewer.log", env=env)
    deadline = time.monotonic() + 30
    while "Listening for gRPC" not in (tmp_path / "viewer.log").read_text():
        assert viewer.poll() is None and time.monotonic() < deadline, (tmp_path / "viewer.log").read_text()
        time.sleep(0.05)
    return viewer, got


def test_lockstep_fig6_across_the_machines_is_bit_identical_to_in_process_and_streams_to_the_viewer(
        bench, netns, tmp_path, paper_run):
    docs = docs_blocks()
    (ws_line,), (copy_line,), (board_line,), (collect_line,), (viewer_run,) = (
        docs[k] for k in ("ws-run", "copy-to-board", "board", "collect", "viewer-run"))
    assert viewer_run.startswith(ws_line + " --connect ")      # the main recipe, streaming to the viewer
    viewer, got = _start_viewer(bench, tmp_path)
    cap = Capture(netns, tmp_path, netns.ws_if)
    try:
        done = fly(bench, viewer_run, "logs/hil-fig6")
    finally:
        wire = cap.stop()
        viewer.terminate()
        viewer.wait(20)
    rid = load_json(done["run"] / "run.json")["recording_id"]
    # the page's commands are the ones printed and run (the recording id is each run's own)
    url = viewer_run.split("--connect ")[1]
    assert done["copy"] == copy_line
    assert done["fcs"] == board_line.replace("RECORDING_ID", rid).replace("--telemetry rrd", f"--telemetry rrd,connect:{url}")
    assert done["back"] == collect_line and done["hsv_rc"] == 0 and done["fcs_rc"] == 0
    _, ref = paper_run("fig6")
    hist = load_history(done["run"] / "history.npz")
    assert len(hist["t_s"]) == 60_000
    assert_same_history(hist, ref.history, sorted(ref.history))
    plant, fcs = load_json(done["run"] / "plant_summary.json"), load_json(done["run"] / "fcs_summary.json")
    assert plant["address"] == f"{WORKSTATION_ADDR}:14600" and plant["fcs_address"].startswith(BOARD_ADDR + ":")
    assert fcs["addresses"]["own"] == plant["fcs_address"] and fcs["key_id"] == plant["key_id"]
    assert (done["run"] / "run.rrd").stat().st_size > 0 and (bench.board / "logs/hil-fig6/fcs.rrd").exists()
    # each machine keeps its own replay state beside its copy of the key (a restart on either refuses old frames)
    assert (bench.board / "logs/hil-fig6/link.key.replay-1-1.json").exists()
    assert (done["run"] / "link.key.replay-2-1.json").exists()
    assert not (bench.board / "logs/hil-fig6/link.key.replay-2-1.json").exists()
    from fcs.runtime.telemetry.readback import read_rrd
    seen, local = read_rrd(got), read_rrd(done["run"] / "fcs.rrd")
    fcs_paths = [p for p in local.entities if p.startswith("/fcs/")]
    assert fcs_paths and all(p in seen.entities for p in fcs_paths)     # the board's telemetry reached the viewer
    _only_the_pair(wire)        # the telemetry's TCP too: on the pair's addresses only
    print("lockstep across the veth:", plant["x_realtime"], "x real time; step round trip p50/p99",
          plant["latency_us"]["p50"], plant["latency_us"]["p99"], "us; frames on the wire", wire["frames"],
          "largest UDP payload", wire["max_udp_payload"], "B; viewer entities", len(seen.entities))


def _compare_with_in_process(hist: dict, seconds: float) -> dict:
    ref = run_inprocess(load_scenario("fig2", duration_s=seconds)).history
    n = min(len(hist["t_s"]), len(ref["t_s"]))
    dh = np.abs(hist["h_ft"][:n] - ref["h_ft"][:n])
    return {"max_dh_ft": float(np.max(dh)), "max_dE_deg": float(np.degrees(np.max(np.abs(hist["elevator_rad"][:n])))),
            "ref_max_dE_deg": float(np.degrees(np.max(np.abs(ref["elevator_rad"][:n])))), "n": n}


def _fly_20_s(bench, block: str, run_rel: str):
    """The docs' real-time run `block` for 20 s: (run folder, metrics, its comparison with in process)."""
    line, = docs_blocks()[block]
    run = fly(bench, line + " --duration 20", run_rel)["run"]
    return run, load_json(run / "metrics.json"), _compare_with_in_process(load_history(run / "history.npz"), 20.0)


@pytest.mark.realtime
def test_realtime_fig2_across_the_machines_meets_its_in_process_figures(bench, netns):
    run, m, cmp = _fly_20_s(bench, "rt-run", "logs/hil-fig2")
    sync = load_json(run / "fcs_summary.json")["timesync"]
    print("real time across the veth:", {k: m.get(k) for k in ("plant_achieved_rate_hz", "fcs_achieved_rate_hz",
                                                                "late_commands", "missing_at_deadline")},
          cmp, "latency", m["latency_us"], "clock", {k: sync[k] for k in ("offset_us", "offset_uncertainty_us",
                                                                          "drift_ppm", "min_rtt_us")},
          "downlink", sync["downlink_one_way_us"])
    assert not m["diverged"] and cmp["n"] >= 19_900
    # in-process figures: the same climb to within 10 ft (a real-time run on one machine is within a few ft of
    # the in-process one; 10 ft is the margin for a loaded machine's late samples and slips), and the elevator
    # within the one-machine real-time test's 12 deg (1.2 in process; spikes are a starved flight computer's)
    assert cmp["max_dh_ft"] <= 10.0 and cmp["max_dE_deg"] <= 12.0
    assert abs(m["plant_achieved_rate_hz"] - 1000) < 20
    # one clock here: the estimate must say zero, within its own uncertainty and far within 1 ms
    assert abs(sync["offset_us"]) <= sync["offset_uncertainty_us"] + 1.0 and sync["offset_uncertainty_us"] < 1000
    assert (run / "timing.json").exists() and load_json(run / "timing.json")["clock"]["offset_us"] == sync["offset_us"]


@pytest.mark.realtime
@pytest.mark.acceptance   # 30 s of real time; make test's lossy real-time run: test_realtime_observers (fig7)
def test_the_fault_proxy_between_the_machines_at_5_percent_loss_still_flies(bench, netns):
    _, m, cmp = _fly_20_s(bench, "lossy-run", "logs/hil-lossy")
    up, down = m["fault_proxy"]["up"], m["fault_proxy"]["down"]
    print("5 % loss across the veth:", cmp, "lost up/down", up["dropped_loss"], down["dropped_loss"], "of",
          up["received"], down["received"], "missing at deadline", m["missing_at_deadline"])
    assert not m["diverged"] and cmp["n"] >= 19_900
    assert 0.03 * up["received"] <= up["dropped_loss"] <= 0.07 * up["received"]
    assert 0.03 * down["received"] <= down["dropped_loss"] <= 0.07 * down["received"]
    assert cmp["max_dh_ft"] <= 25.0      # flies: the lossy link's own cost, measured 1-10 ft (README, faults)


def test_without_a_key_neither_side_starts_off_loopback_and_nothing_is_sent(netns, tmp_path):
    before = {ns: netns.counters(ns) for ns in (netns.ws, netns.board)}
    runs = {"fcs": netns.exec(netns.board, f"{ROOT}/.venv/bin/fcs", "--scenario", f"{ROOT}/sim_bridge/scenarios/fig2.toml",
                              "--plant", f"{WORKSTATION_ADDR}:14600", "--run-dir", str(tmp_path / "board")),
            "sim-bridge": netns.exec(netns.ws, f"{ROOT}/.venv/bin/sim-bridge", "--scenario", "fig2", "--bind",
                                     f"{WORKSTATION_ADDR}:14600", "--run-dir", str(tmp_path / "ws"))}
    for name, r in runs.items():
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1, (name, r.stderr)
        assert "signing is mandatory off loopback" in lines[0] and "10.200.0" in lines[0], lines[0]
        assert "Traceback" not in r.stderr and r.stdout == ""
    assert not (tmp_path / "board").exists() and not (tmp_path / "ws").exists()
    for ns in (netns.ws, netns.board):
        after = netns.counters(ns)
        assert after["Udp.OutDatagrams"] == before[ns]["Udp.OutDatagrams"], ns


def test_forged_frames_from_a_third_machine_get_none_accepted(bench, netns, tmp_path, paper_run):
    netns.add_intruder()
    ws_line = (f"{ROOT}/.venv/bin/hsv run --scenario fig2 --mode lockstep --duration 10 --remote-fcs --bind "
               f"{WORKSTATION_ADDR}:14600 --out logs/forged --board board --telemetry off --no-plots")
    run = bench.ws / "logs/forged"
    start, stop, sent_file = tmp_path / "intruder.start", tmp_path / "intruder.stop", tmp_path / "intruder.json"
    cap = Capture(netns, tmp_path, netns.ws_if2, "intruder-capture")
    intruder = None

    def attack_before_the_board_speaks():
        nonlocal intruder
        intruder = netns.start(netns.intruder, [sys.executable, str(SUPPORT / "intruder.py"), WORKSTATION_ADDR, "14600",
                                                str(run / "traffic.tlog"), str(sent_file), str(start), str(stop)],
                               log=tmp_path / "intruder.log")
        wait_for(start, intruder)
        time.sleep(1.0)     # the attack itself: a second of forged frames at a plant with no peer yet

    try:
        done = fly(bench, ws_line, "logs/forged", before_board=attack_before_the_board_speaks)
    finally:
        stop.write_text("{}")
        if intruder is not None:
            intruder.wait(30)
        wire = cap.stop()
    sent = load_json(sent_file)
    plant = load_json(run / "plant_summary.json")
    _, ref = paper_run("fig2")
    hist = load_history(run / "history.npz")
    assert_same_history(hist, {k: v[:10_000] for k, v in ref.history.items()}, sorted(ref.history))
    rejects = plant["rejects"]
    forged_kinds = ("bad_signature", "unsigned", "not_mavlink", "replay")
    from_intruder = sum(n for src, n in plant["socket"]["sources"].items() if src.startswith(INTRUDER_ADDR + ":"))
    print("forged from the third machine:", sent, "read by the plant", from_intruder, "kernel drops (filter)",
          plant["socket"]["kernel_drops"], "rejects", rejects)
    assert sent["replay"] > 0 and sum(sent.values()) > 5000 and from_intruder > 0
    assert rejects["accepted"] == 10_000          # one command per step, the board's (the history says so)
    read_unjudged = plant["socket"]["read_at_close"]      # read and counted at the end, not decoded
    assert sum(rejects.get(k, 0) for k in forged_kinds) >= from_intruder - read_unjudged   # all refused
    # most reached the plant's socket (the rest: after the plant's end, or the kernel's peer-only filter)
    assert from_intruder + plant["socket"]["kernel_drops"] >= sum(sent.values()) // 2
    assert plant["fcs_address"].startswith(BOARD_ADDR + ":")   # never adopted
    assert done["fcs_rc"] == 0
    assert not any(k.startswith("udp") and k.endswith(">" + INTRUDER_ADDR) for k in wire["by_pair"]), wire


@pytest.mark.realtime
@pytest.mark.acceptance   # 20 s of real time; make test: tests/fcs/icd/test_clock_sync.py and the zero offset
# of test_realtime_fig2_across_the_machines_meets_its_in_process_figures
def test_the_offset_estimate_is_within_1_ms_of_an_offset_injected_into_the_boards_clock(bench, netns):
    """The board's monotonic clock 3.7 s ahead and 20 ppm fast (the test-only HSV_TEST_ONLY_CLOCK_SHIFT of
    fcs/runtime/executive/clock.py): theta = plant - fcs = -(3.7 s + 20e-6 x the time since the fcs read it
    first), which lies between the run's flown seconds and its wall seconds since the fcs started."""
    offset_ns, ppm, seconds = 3_700_000_000, 20.0, 15.0
    line = (f"{ROOT}/.venv/bin/hsv run --scenario fig2 --mode realtime --duration {seconds:g} --remote-fcs --bind "
            f"{WORKSTATION_ADDR}:14600 --out logs/shifted --board board --telemetry off --no-plots")
    t0 = time.monotonic()
    done = fly(bench, line, "logs/shifted", board_env={"HSV_TEST_ONLY_CLOCK_SHIFT": f"{offset_ns},{ppm:g}"})
    wall_s = time.monotonic() - t0
    run = done["run"]
    sync = load_json(run / "fcs_summary.json")["timesync"]
    m = load_json(run / "metrics.json")
    early, late = -(offset_ns + ppm * 1e-6 * seconds * 1e9) / 1e3, -(offset_ns + ppm * 1e-6 * wall_s * 1e9) / 1e3
    print("injected -3.7 s - 20 ppm: estimate", sync["offset_us"], "+-", sync["offset_uncertainty_us"], "us (true "
          f"{late:.0f} .. {early:.0f} us), drift", sync["drift_ppm"], "ppm, grid moves later",
          load_json(run / "fcs_summary.json")["grid_moves_later"], "diverged", m["diverged"])
    assert late - 1000.0 <= sync["offset_us"] <= early + 1000.0
    assert abs(sync["drift_ppm"] + ppm) <= 3.0 and sync["offset_jumps"] == 0
    assert not m["diverged"] and done["fcs_rc"] == 0
    assert abs(m["plant_achieved_rate_hz"] - 1000) < 20
    down = sync["downlink_one_way_us"]
    # one-way delays from the first interval on (about 1 s in), less what a loaded machine loses: plausible ones
    assert down["count"] > 0.8 * seconds * 1000 and -sync["offset_uncertainty_us"] <= down["p50"] <= 1000


@pytest.mark.acceptance
@pytest.mark.realtime
def test_realtime_fig2_60_s_across_the_machines_meets_the_one_machine_figures(bench, netns):
    """The whole 60 s (make acceptance): the figures of the one-machine test of the same run
    (test_failsafe_realtime.py), which are the paper's at 60 s with real-time margins."""
    line, = docs_blocks()["ws-run"]
    line = line.replace("fig6", "fig2").replace("lockstep", "realtime")
    done = fly(bench, line, "logs/hil-fig2", tag="rt60")
    m = load_json(done["run"] / "metrics.json")
    print("60 s real time across the veth:", {k: m.get(k) for k in (
        "altitude_settling_time_s", "altitude_overshoot_ft", "altitude_final_error_ft", "speed_max_deviation_fps",
        "elevator_max_abs_deg", "plant_achieved_rate_hz", "fcs_achieved_rate_hz", "late_commands")},
        "timing", m.get("timing"))
    assert not m["diverged"]
    assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= 40.0
    assert m["altitude_overshoot_ft"] <= 40.0 and abs(m["altitude_final_error_ft"]) <= 15.0
    assert m["speed_max_deviation_fps"] <= 1.0 and m["elevator_max_abs_deg"] <= 12.0
    assert abs(m["plant_achieved_rate_hz"] - 1000) < 20
