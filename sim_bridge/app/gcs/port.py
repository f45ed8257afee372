"""The plant's ground-station port: a vehicle for MAVProxy / QGroundControl that cannot be commanded.

One UDP socket on 127.0.0.1 (its own, any free port by default) sending to 127.0.0.1:--gcs-port,
where a ground station listens (`mavproxy.py --master=udpin:127.0.0.1:14550`, QGroundControl's
default). The plant calls `service(status)` once per step with a VehicleStatus it filled
(status.py) and `finish()` at the end of the run; nothing else of the plant is touched, and the
port holds no reference to anything that flies the vehicle.

Sent (vehicle_messages.py): HEARTBEAT of system 2 component 1 (the bench as one vehicle, mode
table in status.py; 1 Hz and at once on a mode change), each followed by the flight computer's
last HEARTBEAT (custom_mode 0 normal, 1 safe) as component 191 while the plant has received one
within 3 s, SYS_STATUS at 1 Hz, ATTITUDE, VFR_HUD,
LOCAL_POSITION_NED, ALTITUDE, GLOBAL_POSITION_INT at --gcs-rate-hz, STATUSTEXT for events (flight
computer online / safe mode on and off / restarted, plant failsafe hold / trim / cleared, divergence,
end of run). Each component is its own stream with its own sequence numbers (frames.py).

Read and answered (read-only): PARAM_REQUEST_LIST / PARAM_REQUEST_READ -> PARAM_VALUE of the flight
computer's gains (params.py); PARAM_SET -> refused: PARAM_ERROR (MAV_PARAM_ERROR_READ_ONLY, or
DOES_NOT_EXIST) and the unchanged PARAM_VALUE; COMMAND_LONG / COMMAND_INT -> COMMAND_ACK: ACCEPTED
only for MAV_CMD_REQUEST_MESSAGE of HEARTBEAT or AUTOPILOT_VERSION and for
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (answered with the message), UNSUPPORTED for other requests
(MAV_CMD_REQUEST_* / MAV_CMD_GET_*) and unknown command numbers, DENIED for every other command;
MISSION_REQUEST_LIST -> MISSION_COUNT 0; FILE_TRANSFER_PROTOCOL -> NAK (no files; MAVProxy then
fetches parameters with PARAM_REQUEST_LIST at once); TIMESYNC requests -> answered. Everything else
is counted by message type and ignored. Answers go to the datagram's source address.

Bounded: at most --gcs-rx-per-step datagrams per call and --gcs-rx-per-s per second (token bucket);
the rest waits in the kernel (64 KiB receive buffer), whose drops are counted (receiver.py); at most
3 frames sent per call (transmitter.py) and 64 answers queued (requests.py; more are counted as
dropped). At finish() what is still queued in the kernel is read and counted (not answered). So every
datagram that reached the socket is in the summary: by kind (reject reason or message type) or as a
kernel drop. The port is three parts joined here: receiving (receiver.py, on the project's one
socket class fcs.icd.endpoint.UdpEndpoint), sending (transmitter.py) and the events it tells
(events.py).
"""

from __future__ import annotations

import os

from fcs.icd.signing import SigningClock
from fcs.icd.tlog_writer import TlogWriter
from fcs.runtime.executive.clock import monotonic_ns
from fcs.runtime.executive.histogram import LatencyHistogram
from sim_bridge.app.gcs.events import GcsEvents
from sim_bridge.app.gcs.params import ParamTable
from sim_bridge.app.gcs.receiver import GcsReceiver
from sim_bridge.app.gcs.requests import GcsRequests
from sim_bridge.app.gcs.status import MODE_ENDED, MODE_NAMES, VehicleStatus
from sim_bridge.app.gcs.transmitter import GcsTransmitter
from sim_bridge.app.gcs.vehicle_messages import VehicleMessages


class GcsPort:
    def __init__(self, dialect, params: ParamTable, peer_port: int, bind_port: int = 0, rate_hz: int = 10,
                 signing: str = "off", key: bytes | None = None, rx_per_step: int = 8, rx_per_s: int = 400,
                 tlog_path: str | os.PathLike | None = None, title: str = "", clock_ns=monotonic_ns) -> None:
        self.d = dialect
        self.signing = signing
        self.title = title
        self._now = clock_ns
        self.msgs = VehicleMessages(dialect)
        self.events = GcsEvents(dialect, self.msgs)
        self.requests = GcsRequests(dialect, params, self.msgs, lambda: self.events.mode)
        self.params = self.requests.params
        self.tlog = TlogWriter(tlog_path) if tlog_path else None
        clock = SigningClock()
        try:
            self.rx = GcsReceiver(dialect, signing, key, clock, bind_port, ("127.0.0.1", int(peer_port)),
                                  rx_per_step, rx_per_s, self.tlog, self.requests.handle)
        except OSError:
            if self.tlog is not None:
                self.tlog.close()
            raise
        self.tx = GcsTransmitter(dialect, self.rx.ep, self.msgs, key if signing != "off" else None, clock,
                                 rate_hz, self.tlog, clock_ns)
        self.port = self.rx.ep.port
        self.peer = self.rx.ep.peer
        self._started = self._ended = False
        self._status: VehicleStatus | None = None
        self.service_cost = LatencyHistogram(n_bins=2000, bin_ns=1000)  # wall time of one service() call

    @property
    def rx_datagrams(self) -> int:
        return self.rx.datagrams

    # -- the plant's calls --------------------------------------------------------------------------
    def service(self, s: VehicleStatus) -> None:
        """One call per plant step: track the status, read a bounded number of datagrams, send <= 3 frames."""
        t_cost = monotonic_ns()
        now = self._now()
        self._status = s
        if not self._started:
            self._started = True
            self.tx.start(now, lambda: self.rx.rejected)
            self.events.event(s, self.d.MAV_SEVERITY_INFO, f"hsv-hil: {self.title}" if self.title else "hsv-hil bench")
        self.msgs.update(s)
        self.events.track(s)
        self.rx.receive(now)
        self.tx.transmit(s, self.events, self.requests, now)
        self.service_cost.record(monotonic_ns() - t_cost)

    def finish(self, text: str = "") -> None:
        """End of the run: say so (STATUSTEXT, HEARTBEAT ENDED), send what is queued, and read and count
        (without answering) what is still waiting in the kernel."""
        if self._ended or not self._started:
            self._ended = True
            return
        self._ended = True
        s, ev, tx = self._status, self.events, self.tx
        ev.event(s, self.d.MAV_SEVERITY_INFO, text or f"end of run: {s.step} steps")
        ev.mode = MODE_ENDED
        while ev.texts:
            tx.send(tx.vehicle, ev.texts.popleft(), self.peer)
        while (job := self.requests.next_answer(with_list=False)) is not None:
            tx.send(tx.vehicle, *job)
        tx.send(tx.vehicle, self.msgs.heartbeat(MODE_ENDED), self.peer)
        self.rx.read_rest()

    # -- results ---------------------------------------------------------------------------------------
    def summary(self) -> dict:
        req = self.requests
        tx = {**self.tx.summary(), "answers_dropped": req.answers_dropped, "events_dropped": self.events.events_dropped}
        return {
            "port": self.port, "peer": f"{self.peer[0]}:{self.peer[1]}", "signing": self.signing,
            "mode_names": list(MODE_NAMES),
            "rx": self.rx.summary(req.not_for_us), "tx": tx,
            "service_us": self.service_cost.summary_us(),
            "param_values_sent": self.tx.param_values_sent,
            "param_sets_refused": req.param_sets_refused,
            "commands": dict(sorted(req.commands.items())),
            "events": self.events.events,
            "tlog_frames": self.tlog.frames_appended if self.tlog else 0,
            "tlog_dropped": self.tlog.frames_dropped if self.tlog else 0,
        }

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
        self.rx.ep.close()
