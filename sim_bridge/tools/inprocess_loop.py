"""The in-process closed loop: the plant's node and the flight computer's node over an in-memory link.

The same nodes as the two processes (sim_bridge.app.node.PlantNode, fcs.app.node.FcsNode: executive,
task tables, control task, recorders), the same lockstep order (the plant publishes sample k, the
flight computer's cycle k answers it, the plant's cycle k+1 integrates [t_k, t_k+1] with that
command held), and the wire's quantisation (fcs.icd.wire_units) in the link. So a lockstep run over
UDP reproduces this bit for bit by construction; the tests keep proving it. Nothing is logged.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from fcs.app.node import FcsNode
from fcs.icd.reasons import N_REASONS
from fcs.icd.wire_units import quantise_command, quantise_sensor
from fcs.law.records import ActuatorCommand, SensorSample
from fcs.runtime.executive.clock import MonotonicClock
from sim_bridge.app.history import merge_histories
from sim_bridge.app.node import PlantNode
from sim_bridge.tools.scenario import Scenario

_NO_REJECTS = np.zeros(N_REASONS, dtype=np.uint64)


class _NoRates:
    """Datagram rates (and flood watch) of a link that has no datagrams."""

    rx_hz = tx_hz = unwanted_hz = 0.0

    def update(self, period_s: float = 1.0) -> int:
        return 0


@dataclass
class RunResult:
    scenario: Scenario
    mode: str
    history: dict[str, np.ndarray]
    diverged: bool
    divergence_reason: str
    steps_run: int
    wall_s: float
    extra: dict = field(default_factory=dict)


class _FcsEnd:
    """The flight computer's end of the in-memory link (the attributes FcsNode uses of a link)."""

    counts = _NO_REJECTS
    foreign_in = kernel_drops = 0
    rates = flood = _NoRates()
    last_rx_ns = 0
    end_seen = False

    def __init__(self, plant_end: "_PlantEnd") -> None:
        self.sample = SensorSample()
        self.have_new = False
        self._plant = plant_end

    def drain(self) -> None:
        pass

    def send_command(self, cmd: ActuatorCommand) -> bool:
        p = self._plant
        quantise_command(cmd, p.cmd)
        p.on_command(p.cmd, 0)
        return True

    def housekeeping(self, safe_mode: bool, now_ns: int) -> None:
        pass

    def announce_mode(self, safe_mode: bool) -> None:
        pass


class _PlantEnd:
    """The plant's end of the in-memory link (the attributes PlantNode uses of a link)."""

    counts = _NO_REJECTS
    d = None
    last_latency_ns = 0
    resends = kernel_drops = 0
    rates = flood = _NoRates()

    def __init__(self) -> None:
        self.cmd = ActuatorCommand()
        self.on_command = None
        self.fcs = _FcsEnd(self)

    def publish(self, sample: SensorSample) -> None:
        f = self.fcs
        quantise_sensor(sample, f.sample)
        f.have_new = True

    def drain(self) -> None:
        pass


def build_inprocess(sc: Scenario, timed: bool = False) -> tuple[PlantNode, FcsNode]:
    """The two nodes of scenario `sc` joined by the in-memory link (what run_inprocess flies). Their
    executives run untimed (simulated time only: the same tasks, order and counters, no clock read);
    timed=True times every cycle and task as the processes do."""
    link = _PlantEnd()
    clock = MonotonicClock()
    return (PlantNode(sc.plant_side, link, clock, timed=timed),
            FcsNode(sc.mission, link.fcs, clock, timed=timed))


def fly_inprocess(plant: PlantNode, fcs: FcsNode, after_step=None, skip_cycle=None) -> float:
    """The lockstep order on the two nodes until the run ends or the vehicle diverges; the wall time [s]."""
    fc = fcs.fc
    n = plant.n
    plant_cycle, fcs_cycle = plant.cycle, fcs.cycle
    t0 = time.perf_counter()
    for k in range(n + 1):
        plant_cycle(k)                  # integrates [t_k-1, t_k] with command k-1, publishes sample k
        if after_step is not None and k > 0:
            after_step(k - 1, plant.sim, fc)
        if plant.done:
            break
        if skip_cycle is None or not skip_cycle(k, fc):
            fcs_cycle(k)                # the control task answers sample k
    return time.perf_counter() - t0


def run_inprocess(sc: Scenario, wrap_estimator=None, after_step=None, skip_cycle=None) -> RunResult:
    """Fly scenario `sc` in one process; stops early (diverged) when the plant leaves the envelope.

    wrap_estimator(estimator) -> estimator: e.g. a timing wrapper (sim_bridge.tools.compare.run);
    after_step(k, plant_sim, flight_computer): called once the plant has integrated step k.
    skip_cycle(k, flight_computer) -> bool: True to leave out control cycle k (a stalled flight computer).
    """
    plant, fcs = build_inprocess(sc)
    fc = fcs.fc
    if wrap_estimator is not None:
        fc.estimator = wrap_estimator(fc.estimator)
    wall = fly_inprocess(plant, fcs, after_step, skip_cycle)
    hist = merge_histories(plant.hist.result(), fcs.rec.result())
    return RunResult(sc, "inprocess", hist, bool(plant.diverged), plant.diverged, plant.k, wall,
                     {"input_rejects": list(fc.input_rejects), "perf": fcs.exec.summary()})
