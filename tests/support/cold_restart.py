"""The cold restart in process: the reference of the real-time SIGKILL-and-resume test.

The flight computer checkpoints at step `checkpoint_step`, dies at `kill_step` and commands again at
`takeover_step`, warm-restarted from that checkpoint (fcs.law.flight_computer.FlightComputer.set_state, warm_restart):
the plant meanwhile does what its failsafe does (sim_bridge.app.failsafe): it holds the last command,
and after 50 + 200 ms of silence applies the nominal trim. Deterministic: the same law, plant and
scenario, no link, no clock.

Why a reference at all: what the elevator does in the second after the takeover depends on how long
the vehicle flew on trim before it, which is how long the restart took, which is the machine's load
(1.3 s idle, 1.95 s with a core busy here). In process fig2's elevator moves from the trim by 0.9 deg
in that second after 1.0 s of silence, 1.7 after 1.3 s, 3.1 after 1.6 s and 5.5 after 1.95 s, with at
most 0.05 deg between two commands: the law correcting the drift, faded in from the applied position,
not a kick. The real-time run is judged against this continuation of the same silence.
"""
from __future__ import annotations

import copy

import numpy as np

from fcs.law.records import ActuatorCommand
from sim_bridge.app.failsafe import CommandFailsafe
from sim_bridge.tools.inprocess_loop import build_inprocess, fly_inprocess
from sim_bridge.tools.scenario import load_scenario

_FAILSAFE = CommandFailsafe()   # the plant's defaults: HOLD after timeout_ms, TRIM after a further grace_ms
HOLD_MS, GRACE_MS = _FAILSAFE.timeout_ns // 1_000_000, _FAILSAFE.grace_ns // 1_000_000
WINDOW = 1000                    # steps after the takeover that are judged


def cold_restart_elevator_deg(scenario: str, checkpoint_step: int, kill_step: int, takeover_step: int) -> np.ndarray:
    """The applied elevator [deg] of the in-process run with that restart, up to WINDOW steps after it."""
    if not checkpoint_step < kill_step <= takeover_step:
        raise ValueError(f"need checkpoint < kill <= takeover, got {checkpoint_step}, {kill_step}, {takeover_step}")
    sc = load_scenario(scenario, duration_s=(takeover_step + WINDOW + 10) * 1e-3)
    plant, fcs = build_inprocess(sc)
    fc, saved = fcs.fc, {}
    trim = ActuatorCommand()
    trim.elevator_rad, trim.throttle = plant.trim_elevator, plant.trim_throttle

    def skip(k: int, _fc) -> bool:
        if k == checkpoint_step + 1:           # the checkpoint holds the state after step checkpoint_step
            saved["state"] = copy.deepcopy(fc.state())
        if kill_step <= k < takeover_step:
            if k - kill_step >= HOLD_MS + GRACE_MS:
                trim.step = k
                fcs.link.send_command(trim)
            return True
        if k == takeover_step:
            fc.set_state(saved["state"], warm_restart=True)
        return False

    fly_inprocess(plant, fcs, skip_cycle=skip)
    return np.degrees(np.asarray(plant.hist.result()["elevator_rad"]))


def takeover_figures(elevator_deg: np.ndarray, takeover_step: int) -> tuple[float, float]:
    """(the elevator's excursion over the WINDOW steps from the takeover against the command applied
    just before it, the largest change between two consecutive applied commands in that window) [deg]."""
    k0 = takeover_step
    w = elevator_deg[k0 - 1:k0 + WINDOW]
    return float(np.max(np.abs(w - w[0]))), float(np.max(np.abs(np.diff(w))))
