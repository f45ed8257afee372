"""The plant's link to a redundant pair of flight computers: two lanes on the plant's one UDP port.

`LaneLinks` is an FcsLink (same attributes for the node and the loops) that knows two senders:
lane A (system 1, the primary) and lane B (system 3, `fcs --standby`). A datagram goes to the
receiver of the lane whose system id its header names (anything else to lane A's, which refuses it
like today); each lane's receiver checks signature, sender, freshness (its own replay table) and
step on its own, so a frame forged with the standby's ids is refused like any forged frame, and the
two lanes' step counters never mix. Each lane's address is learned from its first authentic frame
and followed when it changes (a restarted lane).

Every sample goes to both lanes, encoded once, with PLANT_LANE_B_ACTIVE set while lane B is the
active one (sim_bridge.app.lanes.LaneArbiter decides, in `drain()` in real time and before each
resend in lockstep, from what it hears: each lane's commands, its HSV_LANE_STATUS (step, last sync)
and its HEARTBEAT (safe mode or not)). A valid command of the lane that is not active is refused and counted, never
passed to the node (`handle` returns OTHER for it, so the lockstep loop ignores it). Lockstep: before
sample k goes out, the standby must have run within `window_steps` of it (its HSV_LANE_STATUS says
how far; a standby silent for `alive_ms` is not waited for): a standby never falls so far behind that
its socket overflows and it loses a sample, which would end its bit-identity with the primary.
"""
from __future__ import annotations

import struct
import time

import numpy as np

from fcs.icd import reasons as R
from fcs.icd.codec import FCS_COMPONENT_ID, STANDBY_SYSTEM_ID, CommandReceiver
from fcs.icd.mavlink_frame import MAGIC_V2, PAYLOAD_OFFSET
from fcs.icd.standard import CUSTOM_MODE_SAFE, timesync_reply
from fcs.law.records import PLANT_LANE_B_ACTIVE, ActuatorCommand
from fcs.runtime.event_ids import PLANT_LANES
from fcs.runtime.executive.clock import monotonic_ns
from sim_bridge.app.fcs_link import FcsLink
from sim_bridge.app.lanes import LANE_NAMES, LaneArbiter

# Events, in the plant lanes' block (rendered by sim_bridge.app.telemetry's table); value in the comment.
EV_LANE_TO_A = PLANT_LANES.code(0)      # silence of lane B when deposed [ms]
EV_LANE_TO_B = PLANT_LANES.code(1)      # silence of lane A when deposed [ms]
EV_LANE_REFUSED = PLANT_LANES.code(2)   # lane (0 A, 1 B) whose command was refused: it is not the active lane
_STATUS = struct.Struct("<IIIIBB")


class _NoEvents:
    def event(self, code: int, value: float = 0.0) -> None:
        pass


class LaneLinks(FcsLink):
    """Both lanes of a redundant pair behind one port; see the module docstring."""

    def __init__(self, key: bytes, bind: tuple[str, int], tlog_path: str | None = None, *, lockstep: bool,
                 switch_ms: float = 35.0, alive_ms: float = 500.0, steady_ms: float = 500.0, window_steps: int = 200,
                 log=None) -> None:
        super().__init__(key, bind, tlog_path, log=log)
        self.rxs = (self.rx, CommandReceiver(key, STANDBY_SYSTEM_ID, FCS_COMPONENT_ID, clock=self.rx.clock,
                                             dialect=self.d))
        self.cmds = (self.cmd, ActuatorCommand())
        self.counts = np.zeros(R.N_REASONS, dtype=np.uint64)   # both lanes (the node's telemetry reads it)
        self.arbiter = LaneArbiter(2, switch_ms, alive_ms, steady_ms=steady_ms)
        self.lockstep = lockstep
        self.window_steps = int(window_steps)
        self.log = log or (lambda msg: None)
        self.events = _NoEvents()
        self.addr: list = [None, None]     # lane B's address (lane A's is also ep.peer)
        self.addr_changes = [0, 0]
        self.heard = [False, False]
        self.status_step = [-1, -1]        # last HSV_LANE_STATUS step of each lane
        self.status_skipped = [0, 0]
        self.flow_waits = 0
        self.flow_wait_s = 0.0
        self._refused_reported = [False, False]
        self._status_id = self.d.MAVLink_hsv_lane_status_message.id
        self._sample_step = -1

    @property
    def active_lane(self) -> int:
        return self.arbiter.active

    # -- receiving ---------------------------------------------------------------------------------
    def handle(self, n: int) -> int:
        buf = self.ep.rx_buf
        lane = 1 if n > 6 and buf[0] == MAGIC_V2 and buf[5] == STANDBY_SYSTEM_ID else 0
        rx, cmd = self.rxs[lane], self.cmds[lane]
        prev_step = rx.last_step
        r = rx.decode(buf, n, cmd)
        self.counts[r] += 1
        if not R.is_authentic(r):
            return r
        now = monotonic_ns()
        self._heard(lane, now)
        if self.tlog is not None:
            self.tlog.append(memoryview(buf)[:n])
        if r != R.ACCEPTED:
            self._other_of(lane)
            return r
        if not self.arbiter.command(lane, now, cmd.step):
            # A refused command leaves its lane's step counter where it was: if the lane becomes the active
            # one again before the next sample (lockstep: a switch back and forth on one step), its answer
            # to the resent sample is that same step, and must not be taken for a duplicate (a livelock).
            rx.last_step = prev_step
            if not self._refused_reported[lane]:
                self._refused_reported[lane] = True
                self.events.event(EV_LANE_REFUSED, lane)
                self.log(f"lane {LANE_NAMES[lane]}: command for step {cmd.step} refused: lane "
                         f"{LANE_NAMES[self.arbiter.active]} is the active one")
            return R.OTHER    # never applied; the lockstep loop must not take it for its answer
        self._refused_reported[lane] = False
        self.cmd, self.rx = cmd, rx
        if self.on_command is not None:
            self.on_command(cmd, self.ep.rx_mono_ns)
        return r

    def _heard(self, lane: int, now: int) -> None:
        self.arbiter.heard(lane, now)
        src = self.ep.last_source
        if lane == 0:
            self.ep.adopt_source()
        if src != self.addr[lane]:
            if self.addr[lane] is not None:
                self.addr_changes[lane] += 1
                self.log(f"lane {LANE_NAMES[lane]} now speaks from {src[0]}:{src[1]}")
            elif lane == 1:
                self.log(f"standby lane B connected from {src[0]}:{src[1]}")
            self.addr[lane] = src
        if not self.heard[lane]:
            self.heard[lane] = True
            self.connected = all(self.heard)

    def _other_of(self, lane: int) -> None:
        rx = self.rxs[lane]
        if rx.verifier.msgid == self._status_id:
            self._status(lane, rx)
            return
        msg = rx.other_message()
        kind = msg.get_type() if msg is not None else ""
        if kind == "TIMESYNC" and msg.tc1 == 0:
            frame = self.enc.encode_message(timesync_reply(self.d, msg, self.ep.rx_mono_ns))
            self._send_lane(lane, frame)
        elif kind == "HEARTBEAT":
            self.arbiter.mode(lane, msg.custom_mode == CUSTOM_MODE_SAFE)
            if lane == self.arbiter.active:
                self.fcs_mode, self.fcs_heartbeat_ns = msg.custom_mode, monotonic_ns()
        elif kind == "PARAM_VALUE":
            self.params.set_value(msg.param_id, msg.param_value)

    def _status(self, lane: int, rx) -> None:
        """HSV_LANE_STATUS: how far the lane's law has run (struct, no message object)."""
        payload = bytes(self.ep.rx_buf[PAYLOAD_OFFSET:PAYLOAD_OFFSET + rx.verifier.payload_len])
        payload += bytes(_STATUS.size - len(payload)) if len(payload) < _STATUS.size else b""
        step, sync, _withheld, skipped, _lane, _active = _STATUS.unpack_from(payload, 0)
        self.arbiter.status(lane, monotonic_ns(), step, sync)
        self.status_step[lane] = step
        self.status_skipped[lane] = skipped

    def restrict_to_peer(self, on: bool) -> bool:
        """No kernel filter with two lanes: the socket's one-peer filter would shut the other lane out
        (each lane's receiver still refuses what is not its own; the receive budget bounds a flood)."""
        return False

    def drain(self, *args, **kwargs) -> None:
        """Everything pending (real time), then arbitrate."""
        super().drain(*args, **kwargs)
        self._arbitrate(monotonic_ns(), self._sample_step + 1)   # the next sample is the new lane's first

    # -- arbitration -------------------------------------------------------------------------------
    def _arbitrate(self, now: int, step: int) -> None:
        """A switch-over if the arbiter says so; `step`: the first sample the new lane answers."""
        if not self.arbiter.update(now, step):
            return
        sw = self.arbiter.switches[-1] if self.arbiter.switches else {}
        self.events.event(EV_LANE_TO_B if self.arbiter.active == 1 else EV_LANE_TO_A, sw.get("silence_ms", 0.0))
        self.log(f"lane switch-over {self.arbiter.n_switches}: lane {sw.get('from')} silent for "
                 f"{sw.get('silence_ms', 0.0):.1f} ms, lane {sw.get('to')} is the active lane from sample {step}")

    def _flag(self, sample) -> None:
        if self.arbiter.active == 1:
            sample.plant_flags |= PLANT_LANE_B_ACTIVE
        else:
            sample.plant_flags &= ~PLANT_LANE_B_ACTIVE

    # -- sending -----------------------------------------------------------------------------------
    def _send_lane(self, lane: int, frame) -> None:
        if lane == 0:
            self.ep.send(frame)
        elif self.addr[1] is not None:
            self.ep.send_to(frame, self.addr[1])
        if self.tlog is not None:
            self.tlog.append(frame)

    def _send(self, frame) -> None:
        """Every frame to both lanes (one encoding, one tlog record)."""
        self.ep.send(frame)
        if self.addr[1] is not None:
            self.ep.send_to(frame, self.addr[1])
        if self.tlog is not None:
            self.tlog.append(frame)

    def publish(self, sample) -> None:
        if self.lockstep:
            self._flow_control(sample.step)
        now = monotonic_ns()
        self.arbiter.arm(now)
        self.arbiter.awake(now)
        self._sample_step = sample.step
        self._flag(sample)
        super().publish(sample)

    def resend(self, sample) -> None:
        self._arbitrate(monotonic_ns(), sample.step)    # lockstep: the active lane has not answered: switch?
        self._flag(sample)
        super().resend(sample)

    def _flow_control(self, k: int) -> None:
        """Lockstep: wait until the standby has run within window_steps of sample k (or is silent)."""
        sb, arb = 1 - self.arbiter.active, self.arbiter
        if not self.heard[sb] or k - self.status_step[sb] <= self.window_steps:
            return
        if arb.last_heard_ns[sb] <= arb.deposed_ns[sb]:
            return    # deposed and not heard since (dead, or stopped): not waited for
        t0 = time.monotonic()
        self.flow_waits += 1
        while k - self.status_step[sb] > self.window_steps:
            if monotonic_ns() - self.arbiter.last_heard_ns[sb] > self.arbiter.alive_ns:
                break    # the standby is gone: the active lane flies on alone
            n = self.ep.recv_wait(0.005)
            if n >= 0:
                self.handle(n)
        self.flow_wait_s += time.monotonic() - t0

    # -- results -----------------------------------------------------------------------------------
    def summary(self) -> dict:
        out = super().summary()
        out["rejects"] = {k: v for k, v in R.counts_by_name(self.counts).items() if v}
        out["lanes"] = {**self.arbiter.summary(),
                        "rejects_by_lane": {LANE_NAMES[i]: {k: v for k, v in R.counts_by_name(rx.counts).items()
                                                            if v and k not in ("accepted", "other")}
                                            for i, rx in enumerate(self.rxs)},
                        "address_changes": dict(zip(LANE_NAMES, self.addr_changes)),
                        "standby_status_step": dict(zip(LANE_NAMES, self.status_step)),
                        "steps_skipped_by_lane": dict(zip(LANE_NAMES, self.status_skipped)),
                        "lockstep_flow_waits": self.flow_waits, "lockstep_flow_wait_s": round(self.flow_wait_s, 3)}
        return out
