"""Failsafes, warm restart and faults in real time (both processes at 1 kHz, seeded fault proxy)."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fcs.app.checkpoint import read_checkpoint
from sim_bridge.tools.telemetry.readback import read_rrd
from cold_restart import cold_restart_elevator_deg, takeover_figures
from hsv_harness import RT_SCHED, hsv, hsv_running, load, wait_for_file, wait_for_step
from sim_bridge.tools.metrics import compute_metrics
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import load_scenario

pytestmark = [pytest.mark.realtime, pytest.mark.process]


def _summary(run, name):
    return json.loads((run / name).read_text())


def _rates_accounted(run) -> dict:
    """The plant steps the wall clock (it integrates every interval, catching up after a late wake-up):
    1000 Hz within 2 %. The fcs's achieved rate depends on the CPU it gets (700-850 Hz with another
    process keeping a core busy): printed, not gated; what must hold is that every tick of its grid is
    either run or counted as skipped, and that the grid itself keeps 1 kHz."""
    m, _ = load(run)
    ex = _summary(run, "fcs_summary.json")["executive"]
    assert abs(m["plant_achieved_rate_hz"] - 1000) < 20
    assert ex["cycles"] == ex["cycles_run"] + ex["ticks_skipped"]
    assert abs((ex["cycles"] - 1) / ex["span_s"] - 1000) < 20
    assert m["late_commands"] is not None
    print("rates plant/fcs", m["plant_achieved_rate_hz"], m["fcs_achieved_rate_hz"], "late commands",
          m["late_commands"], "missing at deadline", m["missing_at_deadline"], "fcs ticks skipped", ex["ticks_skipped"])
    return m


def test_realtime_fig2_smoke_keeps_the_rate_and_accounts_for_every_tick(tmp_path):
    """The real-time mode's smoke test in `make test`: 10 s, the rates and the accounting of the 60 s run."""
    hsv("run", "--scenario", "fig2", "--mode", "realtime", "--duration", "10", "--no-plots", "--out", str(tmp_path),
        *RT_SCHED, timeout=200)
    m = _rates_accounted(tmp_path)
    assert not m["diverged"] and m["elevator_max_abs_deg"] <= 12.0


@pytest.mark.acceptance
def test_realtime_fig2_60_s_tracks_and_reports_rates_and_late_commands(tmp_path):
    # the whole 60 s: the final-error figure (<= 15 ft) is the paper's at 60 s (at 45 s it is 15.8 ft)
    hsv("run", "--scenario", "fig2", "--mode", "realtime", "--out", str(tmp_path), *RT_SCHED, timeout=200)
    m = _rates_accounted(tmp_path)
    assert not m["diverged"]
    assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= 40.0
    assert m["altitude_overshoot_ft"] <= 40.0 and abs(m["altitude_final_error_ft"]) <= 15.0
    assert m["speed_max_deviation_fps"] <= 1.0 and m["elevator_max_abs_deg"] <= 12.0


def test_outage_of_half_a_second_trips_both_failsafes_and_control_resumes(tmp_path):
    # the outage at 12 s of a 20 s run: 5 s before it and 8 s after are compared with the run in process
    hsv("run", "--scenario", "fig2", "--mode", "realtime", "--duration", "20", "--out", str(tmp_path),
        "--faults", "outage=12:0.5,seed=1", *RT_SCHED, timeout=200)
    m, hist = load(tmp_path)
    plant, fcs = _summary(tmp_path, "plant_summary.json"), _summary(tmp_path, "fcs_summary.json")
    fs = plant["failsafe"]
    print("plant failsafe", fs, "fcs safe mode", fcs["safe_mode_entries"], fcs["safe_mode_entry_after_ms"])
    assert fs["hold_entries"] >= 1 and fs["trim_entries"] >= 1 and fs["state"] == "normal"
    assert fs["first_entry_after_silence_ms"] <= 2 * 50.0
    assert fcs["safe_mode_entries"] >= 1 and fcs["safe_mode_entry_after_ms"][0] <= 2 * 20.0
    t = hist["t_s"]
    # control resumed: the flight computer commanded in every second after the outage (how many of the
    # steps it ran depends on the CPU it gets: not gated)
    for t0 in range(13, 19):
        assert np.isfinite(hist["fcs_elevator_rad"][(t >= t0) & (t < t0 + 1)]).any(), t0
    ref = run_inprocess(load_scenario("fig2", duration_s=20.0)).history
    n = min(len(t), len(ref["h_ft"]))  # a real-time run may end a step short (its last interval slipped)
    t, hist, ref = t[:n], {"h_ft": hist["h_ft"][:n]}, {"h_ft": ref["h_ft"][:n]}
    before = np.max(np.abs(hist["h_ft"][(t > 7) & (t < 12)] - ref["h_ft"][(t > 7) & (t < 12)]))
    after = np.max(np.abs(hist["h_ft"][(t >= 12) & (t < 20)] - ref["h_ft"][(t >= 12) & (t < 20)]))
    print(f"altitude vs the in-process reference: before the outage {before:.1f} ft, after {after:.1f} ft")
    assert after - before <= 100.0
    assert not m["diverged"]


def test_sigkilled_fcs_resumes_from_its_checkpoint_without_an_elevator_kick(tmp_path):
    """Cold restart: the fcs is SIGKILLed right after its checkpoint of t = 19.5 s and `fcs --resume` (its own
    command line) is started at once, as a supervisor that sees its child die would. Spec: commanding within
    300 ms of its start (measured on a quiet machine: README); gated at 1 s, a 3.3x margin for a busy 2-core
    machine, without the compiled kernels' load (numba's import and its cache: 0.58-0.81 s here,
    docs/kernels.md, an open finding of issue 19), which is gated apart at 1.6 s (2x). The figures and where
    the time went are printed. The elevator after the takeover is judged against the same restart in process
    (tests/support/cold_restart.py: how far it moves depends on how long the vehicle flew on trim first)."""
    p = subprocess.Popen([sys.executable, "-m", "sim_bridge.tools.cli.main", "run", "--scenario", "fig2", "--mode",
                          "realtime", "--duration", "25", "--out", str(tmp_path), "--keep-parts", *RT_SCHED],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    resumed = None
    try:
        pids = wait_for_file(tmp_path / "pids.json")
        wait_for_file(tmp_path / "fcs.ready")
        argv = [a.decode() for a in open(f"/proc/{pids['fcs']}/cmdline", "rb").read().split(b"\0")[:-1]]
        ready = argv.index("--ready-file")
        argv[ready + 1] = str(tmp_path / "fcs-resumed.ready")
        killed_after = wait_for_step(tmp_path, 19_500, alive=lambda: p.poll() is None)
        os.kill(pids["fcs"], signal.SIGKILL)
        t_start_ns = time.monotonic_ns()
        with open(tmp_path / "fcs-resumed.log", "wb") as log:
            resumed = subprocess.Popen([sys.executable, *argv[1:], "--resume"], stdout=log, stderr=subprocess.STDOUT)
        out, err = p.communicate(timeout=120)
        assert resumed.wait(30) == 0
    finally:
        for proc in (p, resumed):
            if proc is not None and proc.poll() is None:
                proc.kill()
    plant = _summary(tmp_path, "plant_summary.json")
    fs = plant["failsafe"]
    assert fs["hold_entries"] >= 1 and fs["first_entry_after_silence_ms"] <= 2 * 50.0
    assert plant["peer_changes"] == 1 and not plant["diverged"]
    fres = _summary(tmp_path, "fcs_summary_resumed.json")
    up = fres["startup"]
    takeover_ms = (up["first_command_mono_ns"] - t_start_ns) / 1e6
    phases = {k: up[f"{k}_ms"] for k in ("imported", "inputs", "kernels", "node", "ready", "first_sample",
                                         "first_command")}
    kernels_ms = up["kernels_ms"] - up["inputs_ms"]
    print(f"cold restart: killed after the checkpoint of step {killed_after}; fcs --resume commanding "
          f"{takeover_ms:.0f} ms after it was started, {kernels_ms:.0f} ms of it the kernels' load (interpreter "
          f"start {(up['t0_mono_ns'] - t_start_ns) / 1e6:.0f} ms, then since its first statement [ms]: {phases})")
    assert takeover_ms - kernels_ms <= 1000.0
    assert kernels_ms <= 1600.0
    with np.load(tmp_path / "plant_history.npz") as z:
        elev_deg = np.degrees(z["elevator_rad"])
    with np.load(tmp_path / "fcs_history_resumed.npz") as z:
        k0 = int(np.argmax(np.isfinite(z["fcs_elevator_rad"])))
    ck = fres["resumed_from_step"]
    assert 0 < k0 - ck < 3000
    # the kill: the first step from which the applied elevator stays put (the plant's HOLD of the last command)
    kill = next(k for k in range(ck, k0) if np.all(elev_deg[k:k + 20] == elev_deg[k]))
    ref_deg = cold_restart_elevator_deg("fig2", ck, kill, k0)      # the same restart in process (its docstring)
    excursion, jump = takeover_figures(elev_deg, k0)
    ref_excursion, ref_jump = takeover_figures(ref_deg, k0)
    print(f"resumed from the checkpoint of step {ck}, killed at step {kill}, took over at step {k0} ({k0 - kill} ms "
          f"of silence); the second after: elevator excursion {excursion:.2f} deg (in process after the same "
          f"silence {ref_excursion:.2f}), largest change between two commands {jump:.3f} deg (in process "
          f"{ref_jump:.3f}); plant failsafe {fs}")
    # no kick: no jump between two commands (the transfer fades in from the applied position: 0.05 deg in
    # process; 1 deg allows a real-time stale cycle), and the excursion is the in-process law's after the same
    # silence, within the 1 deg band of real time against in process (issue 18)
    assert jump <= 1.0
    assert excursion <= ref_excursion + 1.0
    # every log of the run stays readable
    from pymavlink import mavutil

    from fcs.icd.dialect_loader import register_with_mavutil
    register_with_mavutil()
    tlog = mavutil.mavlink_connection(str(tmp_path / "traffic.tlog"), dialect="hsv")
    n = 0
    while tlog.recv_match() is not None:
        n += 1
    assert n > 20000
    for rrd in ("fcs.rrd", "fcs-resumed.rrd", "plant.rrd", "run.rrd"):
        assert read_rrd(tmp_path / rrd).entities, rrd
    read_checkpoint(tmp_path / "fcs_checkpoint.bin")
    json.loads((tmp_path / "metrics.json").read_text())


@pytest.mark.acceptance   # minutes of real time; make test's lossy real-time run: test_realtime_observers (fig7)
@pytest.mark.parametrize("spec, settle_s, seconds", [("loss=0.05,dup=0.02,reorder=0.01,seed=2", 45.0, 48),
                                                     ("loss=0.20,seed=3", None, 30)])
def test_realtime_fig2_through_a_lossy_link(tmp_path, spec, settle_s, seconds):
    # 48 s: a settling time above the 45 s limit would still show; the degraded case needs no settling
    hsv("run", "--scenario", "fig2", "--mode", "realtime", "--duration", str(seconds), "--out", str(tmp_path),
        "--faults", spec, *RT_SCHED, timeout=200)
    m, _ = load(tmp_path)
    print(spec, {k: m.get(k) for k in ("altitude_settling_time_s", "altitude_final_error_ft", "late_commands",
                                       "missing_at_deadline", "elevator_max_abs_deg")})
    assert not m["diverged"]
    if settle_s is not None:
        assert m["altitude_settling_time_s"] is not None and m["altitude_settling_time_s"] <= settle_s
    else:  # degraded, and the degradation is reported
        up = m["fault_proxy"]["up"]
        assert m["missing_at_deadline"] > 0.1 * seconds * 1000 and up["dropped_loss"] > 0.15 * up["received"]


def test_sigint_to_hsv_run_stops_cleanly_and_keeps_every_log(tmp_path):
    with hsv_running("run", "--scenario", "fig6", "--mode", "realtime", "--duration", "30", "--out", str(tmp_path),
                     run_dir=tmp_path) as (p, _):
        wait_for_step(tmp_path, 2500, alive=lambda: p.poll() is None)   # 2.5 s of flight
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    print(out[-1500:], err[-800:])
    assert p.returncode == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["stopped_by"] == "SIGINT" and 2.5 <= m["duration_s"] < 29.0
    for name in ("plant_summary.json", "fcs_summary.json"):
        assert _summary(tmp_path, name)["exit_reason"] == "stopped by SIGTERM"
    assert read_rrd(tmp_path / "run.rrd").entities["/vehicle/state/h_ft"].n_rows > 100
    assert (tmp_path / "traffic.tlog").stat().st_size > 10000


def test_sigterm_to_the_plant_alone_is_a_requested_stop(tmp_path):
    with hsv_running("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "60", "--out", str(tmp_path),
                     "--telemetry", "off", run_dir=tmp_path) as (p, pids):
        wait_for_step(tmp_path, 500, alive=lambda: p.poll() is None)
        os.kill(pids["plant"], signal.SIGTERM)
        out, err = p.communicate(timeout=60)
    plant = _summary(tmp_path, "plant_summary.json")
    assert plant["exit_reason"] == "stopped by SIGTERM" and 0 < plant["steps"] < 60000
    sc = load_scenario("fig2")
    m, hist = load(tmp_path)
    assert compute_metrics(hist, sc, "lockstep", False)["steps"] == m["steps"]
    print("plant stopped after", plant["steps"], "steps; hsv exit", p.returncode)
