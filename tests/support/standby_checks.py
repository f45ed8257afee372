"""The hot standby's real-time runs and their gates (tests/sim_bridge/tools/test_standby.py and its
acceptance twin): the checks of a takeover, and the link-outage run.

Real time (fig2, 32 s, both lanes and the plant as processes on loopback). The fault comes at an event
of the run, not after a sleep: once the active lane's checkpoint says it has run step 19,500 (t = 19.5 s;
checkpoints are written at 1 Hz, so the fault lands between 19.5 and 20.5 s, later if the lane skipped
the tick of a checkpoint under load; the run lasts 32 s so that 10 s follow the takeover). Not earlier:
in the climb (t = 5 s) a real-time run's elevator itself moves by 0.5-1.4 deg within 100 ms on this
machine (the law on late samples), with or without a takeover, so the 0.5 deg gate would judge that.
The lane that is active then is the one faulted (the plant's log names it: on a loaded machine a
healthy lane can be deposed by a stall of the whole machine before the fault, and then the other
lane is the primary). Figures
measured, the spec, and the gate (with its margin where the figure is a timing one):

  takeover gap: the plant's applied commands, from the deposed lane's last to the new lane's first
      (LaneArbiter: switch after 35 ms of silence to a fresh, healthy standby in step)    spec 50 ms,
      gated at 100 ms (2x: a loaded 2-core machine wakes a sleeping process tens of ms late; the
      figure is printed)
  the new lane's commands refused as not active: 0 (it commands only once a sample says it is
      active, and the arbiter's hysteresis keeps the vehicle with it), gated as is
  elevator change at the takeover: max |dE| over the new lane's first 100 commands against the last
      command applied before it (the plant holds that one through the gap)    0.5 deg, gated as is
  altitude: the takeover's effect on the flight, over the 10 s after it: max |e(t) - e(t_switch)|, e = h - h_ref,
      h_ref the run without the fault in process (deterministic: the law on the same scenario, no link).
      Why not the raw |e|, nor a second real-time run for h_ref: real time itself moves the altitude by
      how late the commands are, which is the machine's load; two real-time runs on a loaded 2-core
      machine differ by 20-80 ft in the climb already, well before any fault. The raw |e| is printed.
      spec 5 ft, gated at 10 ft: a real-time standby run without any fault measures 3.5-4.6 ft on this
      measure on a loaded machine (the decay of the error it had at the fault); an exact gate needs an
      in-process continuation from the checkpoint's state as the reference (not done yet).
  plant failsafe: never TRIM; no HOLD from the fault to 1 s after the takeover while the gap is within
      the plant's 50 ms hold timeout (a gap beyond it is gated above). HOLDs elsewhere (a stall of the
      whole machine, unrelated to the fault) are printed, not gated.
"""
from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np

from hsv_harness import RT_SCHED, checkpoint_step, hsv_running, load

DURATION_S = 32.0
RT = ("run", "--scenario", "fig2", "--mode", "realtime", "--duration", f"{DURATION_S:g}", "--standby", "--no-plots",
      "--telemetry", "off", *RT_SCHED)
FAULT_STEP = 19_500
OUTAGE = "outage=20:1.5,seed=1"     # the proxy's clock starts at the first datagram, the plant's step 0 a few ms later
OUTAGE_FROM_STEP = 19_900
TAKEOVER_GATE_MS = 2 * 50.0
ALTITUDE_GATE_FT = 5.0 + 5.0
HOLD_TIMEOUT_MS = 50.0


def summary(run: Path, name: str) -> dict:
    return json.loads((run / name).read_text())


def active_lane(run: Path) -> str:
    """The lane the plant applies now, from its log's switch-over lines ('A' at the start)."""
    found = re.findall(r"lane ([AB]) is the active lane", (run / "plant.log").read_text(errors="replace"))
    return found[-1] if found else "A"


def fault_run(run: Path, fault) -> tuple[str, int]:
    """A real-time standby run; fault(pid of the active lane, pids) at FAULT_STEP. Returns (lane, step)."""
    with hsv_running(*RT, "--out", str(run), run_dir=run) as (p, pids):
        deadline = time.monotonic() + 120.0    # either lane's checkpoint (a lane writes its own while active)
        while (step := max(checkpoint_step(run), checkpoint_step(run, "fcs_b_checkpoint.bin"))) < FAULT_STEP:
            assert p.poll() is None and time.monotonic() < deadline, f"no checkpoint of step {FAULT_STEP} (at {step})"
            time.sleep(0.005)
        lane = active_lane(run)
        fault(pids["fcs"] if lane == "A" else pids["fcs_b"], pids)
        out, err = p.communicate(timeout=180)
    print(out[-2500:], err[-1500:])
    return lane, step


def check_takeover(run: Path, lane: str, fault_step: int, ref: dict) -> dict:
    """The takeover after the fault at fault_step of lane `lane`: the gates of the module docstring."""
    plant = summary(run, "plant_summary.json")
    sws = [s for s in plant["lanes"]["switches"] if s["from"] == lane and s["step"] >= fault_step]
    assert sws, f"no switch-over away from lane {lane} after step {fault_step}: {plant['lanes']}"
    sw = sws[0]
    _, hist = load(run)
    elev = hist["elevator_rad"]
    k1 = int(sw["first_command_step"])
    kick_deg = float(np.degrees(np.max(np.abs(elev[k1:k1 + 100] - elev[k1 - 1]))))
    k = int(sw["step"])
    assert k + 10_000 <= min(len(hist["h_ft"]), len(ref["h_ft"])), "less than 10 s after the takeover"
    e_ft = hist["h_ft"][k:k + 10_000] - ref["h_ft"][k:k + 10_000]
    dh_ft, raw_ft = float(np.max(np.abs(e_ft - e_ft[0]))), float(np.max(np.abs(e_ft)))
    fs = plant["failsafe"]
    t_end = sw["t_mono_ns"] + 1_000_000_000
    t_fault = sw["t_mono_ns"] - int(sw["silence_ms"] * 1e6) - 5_000_000
    holds = [(tr["t_mono_ns"] - sw["t_mono_ns"]) / 1e6 for tr in fs["transitions"] if tr["to"] == "hold"]
    holds_near = [d for d in holds if t_fault - sw["t_mono_ns"] <= d * 1e6 <= t_end - sw["t_mono_ns"]]
    print(f"lane {lane} faulted after its checkpoint of step {fault_step}: switch-over {sw['from']}->{sw['to']} "
          f"at step {k} after {sw['silence_ms']:.1f} ms of silence; takeover gap {sw['takeover_gap_ms']:.1f} ms "
          f"(spec 50, gate {TAKEOVER_GATE_MS:.0f}); elevator change {kick_deg:.3f} deg (0.5); altitude moved by the "
          f"takeover {dh_ft:.2f} ft over 10 s (spec 5, gate {ALTITUDE_GATE_FT:.0f}; raw {raw_ft:.2f} ft from the run "
          f"in process); plant holds at {holds} ms from the switch, "
          f"trims {fs['trim_entries']}; all switch-overs {plant['lanes']['switch_overs']}")
    assert sw["takeover_gap_ms"] is not None and sw["takeover_gap_ms"] <= TAKEOVER_GATE_MS
    assert plant["lanes"]["commands_refused_not_active"][sw["to"]] == 0, plant["lanes"]
    assert kick_deg <= 0.5
    assert dh_ft <= ALTITUDE_GATE_FT
    assert fs["trim_entries"] == 0
    if sw["takeover_gap_ms"] <= HOLD_TIMEOUT_MS:
        assert not holds_near, holds_near
    assert not plant["diverged"]
    return sw


def fly_link_outage(tmp_path: Path, reference: dict) -> dict:
    """The fault proxy on lane A's link only: 1.5 s of outage from t = 20 s (both directions): lane B takes
    over, lane A flies on behind the outage and comes back as the standby. Returns the switch-over."""
    with hsv_running(*RT, "--out", str(tmp_path), "--faults", OUTAGE, run_dir=tmp_path) as (p, _):
        out, err = p.communicate(timeout=180)
    print(out[-2500:], err[-1500:])
    plant = summary(tmp_path, "plant_summary.json")
    assert [s for s in plant["lanes"]["switches"] if s["step"] < OUTAGE_FROM_STEP] == [], plant["lanes"]  # none before the fault
    first = [s for s in plant["lanes"]["switches"] if s["from"] == "A" and s["step"] >= OUTAGE_FROM_STEP]
    assert first, plant["lanes"]
    check_takeover(tmp_path, "A", OUTAGE_FROM_STEP, reference)
    a = summary(tmp_path, "fcs_summary.json")     # lane A flew on behind the outage and came back as standby
    assert a["exit_reason"] == "done"
    after = [r for r in a["role"]["role_changes"] if r["step"] >= first[0]["step"] - 200]
    assert after and after[0]["role"] == "standby", a["role"]
    return first[0]
