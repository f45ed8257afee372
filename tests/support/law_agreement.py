"""The reference law and the compiled law side by side on the same samples (tests/fcs/law/test_kernels_agree.py).

`fly_both(sc, ...)` flies scenario `sc` in one process with the reference plant, the reference
flight computer in the loop (its commands drive the plant) and the compiled flight computer fed the
very same samples at the very same ticks (open loop: it cannot drift away through the plant), and
returns both sides' signals (fcs.law.signals.SIGNAL_NAMES order) per cycle and both state dicts
(FlightComputer.state()) at a few cycles. `faults` (a Faults) makes the cycles those of a real-time
flight computer having a bad time: samples late or lost (stale cycles), missed cycles, rejected
samples, a safe-mode episode, a warm restart from a checkpoint of the reference (set_state on both)
and a standby-style takeover (set_state without restart), all applied to both alike.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fcs.icd.wire_units import quantise_command, quantise_sensor
from fcs.law.flight_computer import FlightComputer
from fcs.law.kernels.flight_computer import CompiledFlightComputer
from fcs.law.kernels.sync import Twin
from fcs.law.records import ActuatorCommand, SensorSample
from fcs.law.signals import SIGNAL_NAMES
from sim_bridge.plant.plant_sim import PlantSim, make_plant


@dataclass
class Faults:
    seed: int = 7
    late: float = 0.0              # share of samples one tick late
    lost: float = 0.0              # ... and lost
    skip_every: int = 0            # a tick without a cycle every n (a slip)
    reject_every: int = 0          # a sample with a NaN altitude every n (rejected, the command held)
    safe_mode: tuple = ()          # (tick in, tick out): no cycle in between, re-seeded at the first after
    warm_restart_at: int = -1      # both restored from the reference's state() (a checkpoint)
    takeover_at: int = -1          # both set_state(..., warm_restart=False) (a standby taking over)
    pattern: np.ndarray = field(default=None, repr=False)


def _reference_plant(sc) -> PlantSim:
    from dataclasses import replace
    return make_plant(replace(sc.plant_side, plant_kernels="reference"))


def _leaves(d, prefix="", out=None) -> dict:
    out = {} if out is None else out
    for k, v in d.items():
        if isinstance(v, dict):
            _leaves(v, f"{prefix}{k}/", out)
        else:
            out[prefix + k] = np.atleast_1d(np.asarray(v, dtype=float))
    return out


def copy_state(ref: FlightComputer, cmp: CompiledFlightComputer, twin: Twin | None = None) -> None:
    """The reference flight computer's whole state into the compiled one (its buffer and, for the UKF,
    filterpy's x and P, which live in the compiled one's own twin). twin: Twin(ref, cmp's buffer)."""
    (twin or Twin(ref, cmp._b, cmp._banks)).push()
    if ref.estimator.name == "ukf":
        cmp._ref.estimator.ukf.x = ref.estimator.ukf.x.copy()
        cmp._ref.estimator.ukf.P = ref.estimator.ukf.P.copy()


def fly_both(sc, faults: Faults | None = None, state_every: int = 500, resync: bool = False) -> "Flown":
    """Both flight computers on the same samples and ticks (the module docstring); a Flown. resync: the
    compiled one starts every cycle from the reference's state (copy_state), so each cycle's difference
    is that cycle's own arithmetic, not one grown over the run."""
    f = faults or Faults()
    n = sc.n_steps
    plant = _reference_plant(sc)
    ref, cmp = FlightComputer(sc.fcs, sc.schedule), CompiledFlightComputer(sc.fcs, sc.schedule)
    twin = Twin(ref, cmp._b, cmp._banks) if resync else None
    rate = ref.estimator.correct_rate_hz
    div = int(round(1.0 / (rate * sc.dt_s))) if rate else 0
    rng = np.random.default_rng(f.seed)
    u = rng.random(n)
    truth, wire, newest, late_one, seen = SensorSample(), SensorSample(), SensorSample(), SensorSample(), ActuatorCommand()
    have_late = False
    sig_r, sig_c = np.full((n, len(SIGNAL_NAMES)), np.nan), np.full((n, len(SIGNAL_NAMES)), np.nan)
    cmd_r, cmd_c = np.full((n, 5), np.nan), np.full((n, 5), np.nan)
    states = []
    safe_in, safe_out = f.safe_mode if f.safe_mode else (-1, -1)
    for k in range(n):
        plant.sample(truth)
        quantise_sensor(truth, wire)
        if f.reject_every and k % f.reject_every == f.reject_every - 1:
            wire.h_ft = math.nan
        fate = 1 if u[k] < f.late else (2 if u[k] < f.late + f.lost else 0)
        if k == 0:
            fate = 0
        if fate == 0:
            newest.copy_from(wire)
            have_late = False
        elif have_late:
            newest.copy_from(late_one)
            have_late = False
        if fate == 1:
            late_one.copy_from(wire)
            have_late = True
        if k == safe_in:
            ref.enter_safe_mode()
            cmp.enter_safe_mode()
        if k == f.warm_restart_at or k == f.takeover_at:
            d = ref.state()
            warm = k == f.warm_restart_at
            ref.set_state(d, warm_restart=warm)
            cmp.set_state(d, warm_restart=warm)
        skip = (f.skip_every and k % f.skip_every == f.skip_every - 1) or safe_in <= k < safe_out
        if not skip:
            if k == safe_out:
                ref.leave_safe_mode(newest)
                cmp.leave_safe_mode(newest)
            if resync:
                copy_state(ref, cmp, twin)
            cr = ref.step(newest, k)
            cc = cmp.step(newest, k)
            if div and k % div == 5 % div:          # the estimator task's offset in fcs.app.node.FCS_TASKS
                ref.estimator_task(k)
                cmp.estimator_task(k)
            sig_r[k] = ref.signal_array
            sig_c[k] = cmp.signal_array
            cmd_r[k] = cr.elevator_rad, cr.throttle, cr.mode, cr.step, cr.t_us
            cmd_c[k] = cc.elevator_rad, cc.throttle, cc.mode, cc.step, cc.t_us
        else:
            cr = ref.cmd
        if state_every and k % state_every == state_every - 1:
            states.append((k, _leaves(ref.state()), _leaves(cmp.state())))
        quantise_command(cr, seen)
        plant.apply(seen)
        plant.advance()
        if plant.diverged():
            break
    counters = {name: (getattr(ref, name), getattr(cmp, name))
                for name in ("cycles", "stale_cycles", "late_samples", "input_rejects", "safe_mode")}
    return Flown(sig_r, sig_c, cmd_r, cmd_c, states, counters, k + 1)


@dataclass
class Flown:
    """Both sides of fly_both: signals and commands (elevator, throttle, mode, step, t_us) per tick (NaN where
    no cycle ran), state leaves at some ticks, counters (reference, compiled), ticks flown."""

    sig_ref: np.ndarray
    sig_cmp: np.ndarray
    cmd_ref: np.ndarray
    cmd_cmp: np.ndarray
    states: list
    counters: dict
    ticks: int
