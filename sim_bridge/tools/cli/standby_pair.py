"""`hsv run --standby`: the second flight computer (lane B) of a redundant pair, and its run-folder parts.

The plant is started with `--lanes 2`; lane B (`fcs --standby`, system 3) is started before the
primary, on the same plant port, and its ready file gives the cross-channel port the primary is
told (`--cross-channel-port`), so lane A's first state snapshot reaches it. Lane B's output goes to
fcs_b.log, fcs_b_summary.json, fcs_b_history.npz, fcs_b_perf.npz. Its telemetry is off by default
(its channels are lane A's: the run's recording keeps one flight computer; `--standby-arg=--telemetry=rrd`
writes fcs-b.rrd). In real time both lanes wait for their samples in ppoll (fcs.app.pacer), neither spins;
lane B runs at SCHED_FIFO priority STANDBY_PRIORITY, below the primary's, and on a CPU of its own when the
machine has one for each loop and one more (fcs.runtime.executive.rt_policy.plan_cpus).

`combine_lanes` joins the two lanes' histories into the one flight-computer history of the run: each
step from the lane the plant applied (its switch-over list), the other lane where that one has no
row, and `active_lane` (0 A, 1 B) per step.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from fcs.runtime.process.child import ChildProcess

STANDBY_PRIORITY = 55


def plant_args(args) -> list[str]:
    return ["--lanes", "2"] if getattr(args, "standby", False) else []


def start_standby(args, common: list[str], plant_port: int, run_dir: Path, stop):
    """Start lane B and wait until it listens; (child, its cross-channel port), or (child, None) if it failed."""
    cpu = getattr(args, "_cpu_plan", {}).get("standby")
    argv = [sys.executable, "-m", "fcs.app.main", *common, "--plant-port", str(plant_port), "--standby",
            "--ready-file", str(run_dir / "fcs_b.ready"), "--telemetry", "off", "--rt-priority", str(STANDBY_PRIORITY),
            *(["--pin-cpu", str(cpu)] if cpu is not None else []),
            *list(getattr(args, "fcs_args", []) or []), *list(getattr(args, "standby_args", []) or [])]
    child = ChildProcess("fcs_b", argv, run_dir / "fcs_b.log")
    info = child.wait_ready_file(run_dir / "fcs_b.ready", timeout_s=60.0, stop=stop)
    if info is None:
        print(f"hsv: error: the standby flight computer did not start (see {run_dir / 'fcs_b.log'})", file=sys.stderr)
        return child, None
    return child, info.get("xch_port")


def lane_steps(switches: list[dict], n: int) -> np.ndarray:
    """Active lane (0 A, 1 B) per step, from the plant's switch-overs (each from its `step` on)."""
    lane = np.zeros(n)
    for sw in switches:
        k = int(sw.get("step", 0))
        if 0 <= k < n:
            lane[k:] = 0 if sw.get("to") == "A" else 1
    return lane


def combine_lanes(a: dict, b: dict, switches: list[dict]) -> dict:
    """One flight-computer history from both lanes' (see the module docstring)."""
    if not b:
        return a
    if not a:
        a = {k: np.full(0, np.nan) for k in b}
    n = max(len(v) for v in (*a.values(), *b.values()))
    lane = lane_steps(switches, n)
    out = {}
    for key in sorted(set(a) | set(b)):
        va = np.full(n, np.nan)
        vb = np.full(n, np.nan)
        va[:len(a.get(key, ()))] = a.get(key, ())
        vb[:len(b.get(key, ()))] = b.get(key, ())
        first, second = np.where(lane == 1, vb, va), np.where(lane == 1, va, vb)
        out[key] = np.where(np.isnan(first), second, first)
    out["active_lane"] = lane
    return out


def lane_metrics(lanes: dict, fcs_a: dict, fcs_b: dict) -> dict:
    """What metrics.json says of the pair: the plant's arbitration and each lane's own account."""
    def lane(summ: dict) -> dict:
        role = summ.get("role") or {}
        own = summ.get("lanes") or {}
        return {"commands_sent": summ.get("commands_sent"), "commands_withheld": role.get("commands_withheld"),
                "role_changes": role.get("role_changes"), "syncs_applied": own.get("syncs_applied"),
                "drift_elevator_deg_max": own.get("drift_elevator_deg_max"),
                "lockstep_compared": own.get("lockstep_compared"), "lockstep_identical": own.get("lockstep_identical"),
                "exit_reason": summ.get("exit_reason")}
    keys = ("switch_overs", "switches", "commands_applied", "commands_refused_not_active", "max_command_gap_ms",
            "command_gaps_ms", "max_awake_silence_ms", "silences_not_covered", "rejects_by_lane", "active_at_end")
    return {**{k: lanes.get(k) for k in keys}, "A": lane(fcs_a), "B": lane(fcs_b)}


def lane_line(m: dict) -> str:
    """The pair's line of the one-screen summary."""
    sws = "; ".join(f"{s['from']}->{s['to']} at step {s['step']} after {s['silence_ms']:.1f} ms silence"
                    + (f", takeover {s['takeover_gap_ms']:.1f} ms" if s.get("takeover_gap_ms") is not None else "")
                    for s in (m.get("switches") or [])[:3])
    return (f"  lanes                    switch-overs {m.get('switch_overs')} {('(' + sws + ')') if sws else ''}  "
            f"applied {m.get('commands_applied')}  refused (not active) {m.get('commands_refused_not_active')}  "
            f"standby withheld {m['B'].get('commands_withheld')}, syncs {m['B'].get('syncs_applied')}")
