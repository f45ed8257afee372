"""The flight computer's end of the MAVLink link to the plant: endpoint + codec, one record in, one out.

`handle(n)` decodes one received datagram (in `ep.rx_buf`): an accepted HSV_SENSOR lands in `sample`
and sets `have_new`; in lockstep a duplicate of the last sample (the plant resent it: our command
was lost) is answered with the same command, re-signed; TIMESYNC requests are answered and replies
measured (fcs.icd.clock_sync: the plant's clock against ours, from the samples and the exchanges). `drain()` handles what is pending (real time), at most RX_PER_CYCLE datagrams per cycle
(fcs.icd.endpoint). The socket admits the plant's address only (a kernel filter: datagrams of any
other source are dropped before they are queued, and counted as kernel drops). `send_command`,
`housekeeping` (HEARTBEAT, TIMESYNC, HSV_LINK_STATUS and one of the flight computer's parameters at
1 Hz; the flood watch and the replay state, fcs.icd.flood and fcs.icd.replay_state), `announce_mode`
(a HEARTBEAT at once when safe mode starts or ends) and `rates` (updated at 10 Hz) are the node's
outputs; `send_parameters` sends every parameter once the link is up (fcs.app.parameters). The in-process
closed loop has an in-memory link with the same attributes (sim_bridge.tools.inprocess_loop).

Lanes (fcs.app.standby): `lane` 0 is the primary (system 1), 1 the standby (system 3). Every accepted
sample updates `role` from its PLANT_LANE_B_ACTIVE bit; `send_command` sends only while the plant's
newest sample says this lane is the active one (else the command is kept, withheld and counted), and
a resent sample is answered only if it says so. A lone flight computer is lane 0 and always active.
"""
from __future__ import annotations

from fcs.app.parameters import param_value_message
from fcs.app.standby import LaneRole
from fcs.icd import reasons as R
from fcs.icd.clock_sync import ClockSync
from fcs.icd.codec import fcs_codec
from fcs.icd.endpoint import DatagramRates, UdpEndpoint
from fcs.icd.flood import FloodMonitor
from fcs.icd.standard import CUSTOM_MODE_NORMAL, CUSTOM_MODE_SAFE, heartbeat, timesync_reply, timesync_request
from fcs.law.records import PLANT_END_OF_RUN, ActuatorCommand, SensorSample
from fcs.runtime.executive.clock import monotonic_ns


class PlantLink:
    """UDP to the plant at `plant` (host, port; the peer is fixed: foreign sources are dropped), from
    `bind` (host, port; port 0: any free port)."""

    def __init__(self, key: bytes, bind: tuple[str, int], plant: tuple[str, int], lockstep: bool, parameters=(),
                 lane: int = 0) -> None:
        self.key = key
        self.enc, self.rx = fcs_codec(key, lane=lane)
        self.role = LaneRole(lane)
        self.d = self.rx.dialect
        self.ep = UdpEndpoint(bind[1], host=bind[0], peer=plant, lock_peer=True, rx_timestamps=not lockstep,
                              what="fcs --bind")
        self.lockstep = lockstep
        self.sample = SensorSample()
        self.have_new = False
        self.end_seen = False
        self.last_rx_ns = 0             # when the last sample was accepted [ns, CLOCK_MONOTONIC]
        self.on_sample = None           # callback(rx_mono_ns) for each accepted sample (real-time pacing)
        self.last_command: ActuatorCommand | None = None
        self.clock = ClockSync()        # the plant's clock against ours (its stamps on our clock)
        self.commands_sent = 0
        self.first_sample_ns = 0        # when the first sample / command went through [ns, CLOCK_MONOTONIC]
        self.first_command_ns = 0
        self.duplicates_answered = 0
        self.on_resend_withheld = None          # lockstep standby: called for a resend it does not answer
        self.rates = DatagramRates(self.ep)     # rx/tx rates, updated by the node's periodic task
        self.flood = FloodMonitor(self.ep)      # unwanted datagrams per second, updated at 1 Hz
        self.replay = None                      # fcs.icd.replay_state.ReplayKeeper (set by the process)
        self.counts = self.rx.counts            # datagrams by reason code (fcs.icd.reasons)
        self.parameters = list(parameters)      # the flight computer's gains (fcs.app.parameters.parameter_list)
        self._next_param = 0

    @property
    def foreign_in(self) -> int:
        return self.ep.foreign_in

    @property
    def kernel_drops(self) -> int:
        return self.ep.kernel_drops

    def handle(self, n: int) -> int:
        """Decode one datagram of length n; returns its reason code."""
        r = self.rx.decode(self.ep.rx_buf, n, self.sample)
        if r == R.ACCEPTED:
            self.last_rx_ns = monotonic_ns()
            if self.sample.plant_flags & PLANT_END_OF_RUN:
                self.end_seen = True
            else:
                self.have_new = True
                self.clock.on_sample(self.sample.stamp_ns, self.ep.rx_mono_ns or self.last_rx_ns)
                self.role.update(self.sample.plant_flags, self.sample.step)
                if not self.first_sample_ns:
                    self.first_sample_ns = self.last_rx_ns
                if self.on_sample is not None:
                    self.on_sample(self.ep.rx_mono_ns)
        elif r == R.DUPLICATE and self.lockstep and self.last_command is not None:
            resent = self.rx.decoded
            self.role.update(resent.plant_flags, resent.step)
            if self.role.active:
                if self.ep.send(self.enc.encode_command(self.last_command)):
                    self.duplicates_answered += 1
            elif self.on_resend_withheld is not None:
                self.on_resend_withheld()   # the standby: no command, but a sign of life (lane status)
        elif r == R.OTHER:
            self._other()
        return r

    def _other(self) -> None:
        msg = self.rx.other_message()
        if msg is not None and msg.get_type() == "TIMESYNC":
            arrival = self.ep.rx_mono_ns or monotonic_ns()     # the kernel's stamp in real time
            if msg.tc1 == 0:
                self.send_message(timesync_reply(self.d, msg, arrival))
            else:
                self.clock.on_exchange(msg.ts1, msg.tc1, arrival)

    def drain(self) -> None:
        """Handle what is pending now, at most RX_PER_CYCLE datagrams (the rest waits for the next cycle)."""
        self.ep.drain(self.handle)

    def send_command(self, cmd: ActuatorCommand) -> bool:
        self.last_command = cmd
        if not self.role.active:
            self.role.withheld += 1     # the other lane commands: computed, kept, not sent
            return False
        if self.ep.send(self.enc.encode_command(cmd)):
            self.commands_sent += 1
            if not self.first_command_ns:
                self.first_command_ns = monotonic_ns()
            return True
        return False

    def send_message(self, msg) -> None:
        self.ep.send(self.enc.encode_message(msg))

    def hello(self) -> None:
        """A signed HEARTBEAT: the plant learns our address from it (we speak first)."""
        self.send_message(heartbeat(self.d))

    def announce_mode(self, safe_mode: bool) -> None:
        """HEARTBEAT with the custom mode normal / safe (at 1 Hz, and at once on a change)."""
        self.send_message(heartbeat(self.d, critical=safe_mode,
                                    custom_mode=CUSTOM_MODE_SAFE if safe_mode else CUSTOM_MODE_NORMAL))

    def send_parameters(self) -> None:
        """Every parameter once (when the link is up: the plant forwards them to a ground station)."""
        for param in self.parameters:
            self.send_message(param_value_message(self.d, param))

    def housekeeping(self, safe_mode: bool, now_ns: int) -> int:
        """1 Hz: HEARTBEAT, TIMESYNC request, HSV_LINK_STATUS, the next parameter in turn, the replay
        state to its writer; returns the flood watch's verdict (fcs.icd.flood). The node runs the three
        parts below in slots of their own (its rate group), each a fraction of a cycle."""
        self.beat(safe_mode)
        self.report(now_ns)
        return self.watch()

    def beat(self, safe_mode: bool) -> None:
        """HEARTBEAT (the mode) and a TIMESYNC request."""
        self.announce_mode(safe_mode)
        self.send_message(timesync_request(self.d, monotonic_ns()))

    def report(self, now_ns: int) -> None:
        """HSV_LINK_STATUS and the next parameter in turn."""
        self.ep.send(self.enc.encode_link_status(now_ns // 1000, self.ep.datagrams_in, self.ep.datagrams_out,
                                                 self.rx.steps_skipped, 0, self.rx.counts))
        if self.parameters:
            self.send_message(param_value_message(self.d, self.parameters[self._next_param % len(self.parameters)]))
            self._next_param += 1

    def watch(self) -> int:
        """The replay state to its writer; the flood watch's verdict."""
        if self.replay is not None:
            self.replay.capture()
        return self.flood.update()

    def summary(self) -> dict:
        return {
            "commands_sent": self.commands_sent,
            "duplicates_answered": self.duplicates_answered,
            "end_of_run_seen": self.end_seen,
            "link_rejects": {**{k: v for k, v in R.counts_by_name(self.rx.counts).items() if v},
                             **({"foreign_source": self.ep.foreign_in} if self.ep.foreign_in else {})},
            "steps_skipped": self.rx.steps_skipped,
            "timesync": self.clock.summary(),
            "role": self.role.summary(),
            "socket": self.ep.summary(),
            "flood": self.flood.summary(),
            "replay_state": self.replay.summary() if self.replay is not None else None,
        }

    def close(self) -> None:
        self.ep.close()
