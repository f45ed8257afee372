"""The plant's ground-station port: a vehicle for MAVProxy / QGroundControl that cannot be commanded.

One UDP socket on 127.0.0.1 (its own, any free port by default) sending to 127.0.0.1:--gcs-port,
where a ground station listens (`mavproxy.py --master=udpin:127.0.0.1:14550`, QGroundControl's
default). The plant calls `service(status)` once per step with a VehicleStatus it filled
(gcs_status.py) and `finish()` at the end of the run; nothing else of the plant is touched, and the
port holds no reference to anything that flies the vehicle.

Sent (gcs_vehicle_messages.py): HEARTBEAT of system 2 component 1 (the bench as one vehicle, mode
table in gcs_status.py; 1 Hz and at once on a mode change), each followed by the flight computer's
last HEARTBEAT (custom_mode 0 normal, 1 safe) as component 191 while the plant has received one
within 3 s, SYS_STATUS at 1 Hz, ATTITUDE, VFR_HUD,
LOCAL_POSITION_NED, ALTITUDE, GLOBAL_POSITION_INT at --gcs-rate-hz, STATUSTEXT for events (flight
computer online / safe mode on and off / restarted, plant failsafe hold / trim / cleared, divergence,
end of run). Each component is its own stream with its own sequence numbers (gcs_frames.py).

Read and answered (read-only): PARAM_REQUEST_LIST / PARAM_REQUEST_READ -> PARAM_VALUE of the flight
computer's gains (gcs_params.py); PARAM_SET -> refused: PARAM_ERROR (MAV_PARAM_ERROR_READ_ONLY, or
DOES_NOT_EXIST) and the unchanged PARAM_VALUE; COMMAND_LONG / COMMAND_INT -> COMMAND_ACK: ACCEPTED
only for MAV_CMD_REQUEST_MESSAGE of HEARTBEAT or AUTOPILOT_VERSION and for
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (answered with the message), UNSUPPORTED for other requests
(MAV_CMD_REQUEST_* / MAV_CMD_GET_*) and unknown command numbers, DENIED for every other command;
MISSION_REQUEST_LIST -> MISSION_COUNT 0; FILE_TRANSFER_PROTOCOL -> NAK (no files; MAVProxy then
fetches parameters with PARAM_REQUEST_LIST at once); TIMESYNC requests -> answered. Everything else
is counted by message type and ignored. Answers go to the datagram's source address.

Bounded: at most --gcs-rx-per-step datagrams per call and --gcs-rx-per-s per second (token bucket);
the rest waits in the kernel (64 KiB receive buffer), whose drops are read with SO_RXQ_OVFL and, at
the end, from the socket's drop counter in /proc/net/udp; at most
3 frames sent per call and 64 answers queued (gcs_requests.py; more are counted as dropped). At finish() what is still
queued in the kernel is read and counted (not answered). So every datagram that reached the socket is
in the summary: by kind (reject reason or message type) or as a kernel drop.
"""
from __future__ import annotations

import os
import select
import socket
import struct
from collections import deque

from fcs.runtime.executive.clock import monotonic_ns
from fcs.runtime.executive.histogram import LatencyHistogram
from fcs.icd.signing import SigningClock
from fcs.icd.tlog_writer import TlogWriter
from sim_bridge.app.gcs_frames import OK, REJECT_NAMES, GcsFrameReader, GcsStream
from sim_bridge.app.gcs_params import ParamTable
from sim_bridge.app.gcs_requests import GcsRequests
from sim_bridge.app.gcs_status import (FAILSAFE_HOLD, FAILSAFE_NORMAL, FAILSAFE_TRIM, FCS_COMPONENT_ID,
                                           FCS_MODE_SAFE, FCS_MODE_UNKNOWN, GCS_SYSTEM_ID, MODE_ENDED,
                                           MODE_NAMES, VEHICLE_COMPONENT_ID, VehicleStatus, vehicle_mode)
from sim_bridge.app.gcs_vehicle_messages import VehicleMessages

SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)  # Linux value
_U32 = struct.Struct("I")
RCVBUF_BYTES = 64 * 1024
TX_PER_CALL = 3
MAX_EVENTS_KEPT = 200
FCS_HEARTBEAT_FRESH_NS = 3_000_000_000


class GcsPort:
    def __init__(self, dialect, params: ParamTable, peer_port: int, bind_port: int = 0, rate_hz: int = 10,
                 signing: str = "off", key: bytes | None = None, rx_per_step: int = 8, rx_per_s: int = 400,
                 tlog_path: str | os.PathLike | None = None, title: str = "", clock_ns=monotonic_ns) -> None:
        d = self.d = dialect
        self.msgs = VehicleMessages(d)
        self.requests = GcsRequests(d, params, self.msgs, lambda: self._mode)
        self.params = self.requests.params
        self.peer = ("127.0.0.1", int(peer_port))
        self.signing = signing
        self.title = title
        self._now = clock_ns
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
            self._sock.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
            self._ovfl = True
        except OSError:
            self._ovfl = False
        try:
            self._sock.bind(("127.0.0.1", int(bind_port)))
        except OSError as exc:
            self._sock.close()
            raise OSError(exc.errno, f"ground-station port: cannot bind UDP 127.0.0.1:{bind_port}: "
                                     f"{exc.strerror}") from None
        self._sock.setblocking(False)
        self._poll = select.poll()
        self._poll.register(self._sock.fileno(), select.POLLIN)
        self.port = self._sock.getsockname()[1]
        self._buf = bytearray(65536)
        self._bufs = [self._buf]
        self._anc = socket.CMSG_SPACE(4)
        clock = SigningClock()
        self.reader = GcsFrameReader(d, signing, key, clock)
        out_key = key if signing != "off" else None
        self.vehicle = GcsStream(d, GCS_SYSTEM_ID, VEHICLE_COMPONENT_ID, out_key, clock)
        self.fcs = GcsStream(d, GCS_SYSTEM_ID, FCS_COMPONENT_ID, out_key, clock)
        self.tlog = TlogWriter(tlog_path) if tlog_path else None
        self.rx_per_step = int(rx_per_step)
        self.rx_per_s = int(rx_per_s)
        self._burst = float(max(self.rx_per_step, self.rx_per_s // 10))
        self._tokens = self._burst
        self._t_tokens = 0
        period = 1_000_000_000 // max(1, int(rate_hz))
        b = self.msgs
        streams = [(1_000_000_000, None), (1_000_000_000, self._sys_status),
                   (period, b.attitude), (period, b.vfr_hud), (period, b.local_position_ned),
                   (period, b.altitude), (period, b.global_position_int)]
        # spread the streams over the period so that one call sends at most one of them
        self._streams = [[p, i * period // len(streams), fn] for i, (p, fn) in enumerate(streams)]
        self._texts: deque = deque()  # STATUSTEXT frames waiting to be sent (at most 32)
        # state seen in the status record
        self._started = False
        self._ended = False
        self._mode = -1
        self._failsafe = FAILSAFE_NORMAL
        self._fcs_mode = FCS_MODE_UNKNOWN
        self._restarts = 0
        self._diverged_told = False
        self._hb_now = False
        self._status: VehicleStatus | None = None
        self._load_prev = (0.0, 0)
        self._link_prev = (0, 0)
        # counters
        self.rx_by_kind: dict[str, int] = {}
        self.rx_datagrams = 0
        self.rx_rejected = 0
        self.read_at_end = 0
        self.kernel_dropped = 0
        self.budget_deferrals = 0
        self.recv_errors = 0
        self.tx_by_type: dict[str, int] = {}
        self.send_errors = 0
        self.events_dropped = 0
        self.param_values_sent = 0
        self.events: list[dict] = []
        self.service_cost = LatencyHistogram(n_bins=2000, bin_ns=1000)  # wall time of one service() call

    # -- the plant's calls --------------------------------------------------------------------------
    def service(self, s: VehicleStatus) -> None:
        """One call per plant step: track the status, read a bounded number of datagrams, send <= 3 frames."""
        t_cost = monotonic_ns()
        now = self._now()
        self._status = s
        if not self._started:
            self._started = True
            self._t_tokens = now
            self._load_prev = (_cpu_s(), now)
            for st in self._streams:
                st[1] += now
            self._event(s, self.d.MAV_SEVERITY_INFO, f"hsv-hil: {self.title}" if self.title else "hsv-hil bench")
        self.msgs.update(s)
        self._track(s)
        self._receive(now)
        self._transmit(s, now)
        self.service_cost.record(monotonic_ns() - t_cost)

    def finish(self, text: str = "") -> None:
        """End of the run: say so (STATUSTEXT, HEARTBEAT ENDED), send what is queued, and read and count
        (without answering) what is still waiting in the kernel."""
        if self._ended or not self._started:
            self._ended = True
            return
        self._ended = True
        s = self._status
        self._event(s, self.d.MAV_SEVERITY_INFO, text or f"end of run: {s.step} steps")
        self._mode = MODE_ENDED
        while self._texts:
            self._send(self.vehicle, self._texts.popleft(), self.peer)
        while (job := self.requests.next_answer(with_list=False)) is not None:
            self._send(self.vehicle, *job)
        self._send(self.vehicle, self.msgs.heartbeat(MODE_ENDED), self.peer)
        for _ in range(1_000_000):  # bounded: the kernel holds at most RCVBUF_BYTES of datagrams
            n, src = self._recv()
            if n < 0:
                break
            self.read_at_end += 1
            self._handle(n, src, answer=False)
        self._read_kernel_drops()

    def _read_kernel_drops(self) -> None:
        """The socket's drop counter from /proc/net/udp (SO_RXQ_OVFL only reports drops on datagrams
        queued after them, so drops while the queue stayed full would be missed)."""
        try:
            inode = str(os.fstat(self._sock.fileno()).st_ino)
            with open("/proc/net/udp") as fh:
                for line in fh:
                    cols = line.split()
                    if len(cols) > 12 and cols[9] == inode:
                        self.kernel_dropped = max(self.kernel_dropped, int(cols[-1]))
                        self._ovfl = True
                        return
        except (OSError, ValueError):
            pass

    # -- status tracking (events) -------------------------------------------------------------------
    def _event(self, s, severity: int, text: str) -> None:
        if len(self.events) < MAX_EVENTS_KEPT:
            self.events.append({"t_s": round(s.t_us / 1e6, 3) if s is not None else None,
                                "severity": self.d.enums["MAV_SEVERITY"][severity].name[len("MAV_SEVERITY_"):],
                                "text": text})
        for msg in self.msgs.statustext(severity, text):
            if len(self._texts) < 32:
                self._texts.append(msg)
            else:
                self.events_dropped += 1

    def _track(self, s: VehicleStatus) -> None:
        d = self.d
        mode = vehicle_mode(s)
        if mode != self._mode:
            self._mode = mode
            self._hb_now = True
        if s.failsafe != self._failsafe:
            if s.failsafe == FAILSAFE_HOLD:
                self._event(s, d.MAV_SEVERITY_WARNING, "plant failsafe HOLD: no valid command, last one held")
            elif s.failsafe == FAILSAFE_TRIM:
                self._event(s, d.MAV_SEVERITY_CRITICAL, "plant failsafe TRIM: trim throttle and elevator")
            else:
                self._event(s, d.MAV_SEVERITY_NOTICE, "plant failsafe cleared: commands back")
            self._failsafe = s.failsafe
        if s.fcs_mode != self._fcs_mode:
            if self._fcs_mode == FCS_MODE_UNKNOWN:
                self._event(s, d.MAV_SEVERITY_INFO, "flight computer online" +
                            (" in safe mode" if s.fcs_mode == FCS_MODE_SAFE else ""))
            elif s.fcs_mode == FCS_MODE_SAFE:
                self._event(s, d.MAV_SEVERITY_WARNING, "flight computer: safe mode on")
            else:
                self._event(s, d.MAV_SEVERITY_NOTICE, "flight computer: safe mode off")
            self._fcs_mode = s.fcs_mode
        if s.fcs_restarts != self._restarts:
            self._restarts = s.fcs_restarts
            self._event(s, d.MAV_SEVERITY_NOTICE, "flight computer restarted (new address)")
        if s.diverged and not self._diverged_told:
            self._diverged_told = True
            self._event(s, d.MAV_SEVERITY_EMERGENCY, f"vehicle left the envelope: {s.diverged}")

    # -- receiving ------------------------------------------------------------------------------------
    def _recv(self) -> tuple[int, tuple | None]:
        for _ in range(8):
            try:
                n, anc, _flags, src = self._sock.recvmsg_into(self._bufs, self._anc)
            except BlockingIOError:
                return -1, None
            except OSError:  # e.g. ECONNREFUSED: nobody listens at the peer address
                self.recv_errors += 1
                continue
            for level, kind, data in anc:
                if level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL and len(data) >= 4:
                    self.kernel_dropped = _U32.unpack_from(data)[0]
            self.rx_datagrams += 1
            return n, src
        return -1, None

    def _receive(self, now: int) -> None:
        self._tokens = min(self._burst, self._tokens + (now - self._t_tokens) * self.rx_per_s * 1e-9)
        self._t_tokens = now
        for _ in range(self.rx_per_step):
            if self._tokens < 1.0:
                if self._poll.poll(0):
                    self.budget_deferrals += 1
                return
            n, src = self._recv()
            if n < 0:
                return
            self._tokens -= 1.0
            self._handle(n, src, answer=True)

    def _count(self, kind: str) -> None:
        self.rx_by_kind[kind] = self.rx_by_kind.get(kind, 0) + 1

    def _handle(self, n: int, src, answer: bool) -> None:
        r = self.reader.check(self._buf, n)
        if r != OK:
            self.rx_rejected += 1
            self._count(REJECT_NAMES[r])
            return
        self._count(self.reader.cls.msgname)
        if self.tlog is not None:
            self.tlog.append(memoryview(self._buf)[:n])
        if answer:
            self.requests.handle(self.reader, self._buf, src)

    # -- sending ---------------------------------------------------------------------------------------
    def _send(self, stream: GcsStream, msg, dest) -> None:
        frame = stream.encode(msg)
        name = msg.msgname
        self.tx_by_type[name] = self.tx_by_type.get(name, 0) + 1
        try:
            self._sock.sendto(frame, dest)
        except OSError:
            self.send_errors += 1
        if self.tlog is not None:
            self.tlog.append(frame)
        if name == "PARAM_VALUE":
            self.param_values_sent += 1

    def _send_heartbeats(self, s: VehicleStatus, now: int) -> None:
        """The vehicle's HEARTBEAT, then the flight computer's (if it sent one within 3 s): in this
        order, so that a ground station locks onto component 1 as the autopilot (MAVProxy takes the
        first HEARTBEAT it sees)."""
        self._send(self.vehicle, self.msgs.heartbeat(self._mode), self.peer)
        if s.fcs_heartbeat_ns and now - s.fcs_heartbeat_ns < FCS_HEARTBEAT_FRESH_NS:
            self._send(self.fcs, self.msgs.fcs_heartbeat(s.fcs_mode), self.peer)

    def _sys_status(self, s):
        now = self._now()
        cpu, t = _cpu_s(), now
        load = 1000.0 * (cpu - self._load_prev[0]) / max(1e-9, (t - self._load_prev[1]) * 1e-9)
        self._load_prev = (cpu, t)
        rejected = int(s.link_counts[2:].sum()) if s.link_counts is not None else 0
        d_in = s.link_datagrams_in - self._link_prev[0]
        d_rej = rejected - self._link_prev[1]
        self._link_prev = (s.link_datagrams_in, rejected)
        drop = 10000.0 * d_rej / d_in if d_in > 0 else 0.0
        return self.msgs.sys_status(s, self._mode, int(load), int(drop), rejected, self.rx_rejected)

    def _transmit(self, s: VehicleStatus, now: int) -> None:
        budget = TX_PER_CALL
        if self._hb_now:
            self._hb_now = False
            self._streams[0][1] = now + self._streams[0][0]
            self._send_heartbeats(s, now)
            budget -= 1
        while budget > 0 and self._texts:
            self._send(self.vehicle, self._texts.popleft(), self.peer)
            budget -= 1
        while budget > 0 and (job := self.requests.next_answer()) is not None:
            self._send(self.vehicle, *job)
            budget -= 1
        if budget > 0:
            for st in self._streams:
                if now >= st[1]:
                    period = st[0]
                    st[1] = st[1] + period if now - st[1] < period else now + period
                    if st[2] is None:
                        self._send_heartbeats(s, now)
                    else:
                        self._send(self.vehicle, st[2](s), self.peer)
                    break

    # -- results ---------------------------------------------------------------------------------------
    def summary(self) -> dict:
        return {
            "port": self.port, "peer": f"{self.peer[0]}:{self.peer[1]}", "signing": self.signing,
            "mode_names": list(MODE_NAMES),
            "rx": {"datagrams": self.rx_datagrams, "by_kind": dict(sorted(self.rx_by_kind.items())),
                   "rejected": self.rx_rejected, "not_for_us": self.requests.not_for_us,
                   "read_at_end_unanswered": self.read_at_end,
                   "kernel_dropped": self.kernel_dropped if self._ovfl else None,
                   "budget_deferrals": self.budget_deferrals, "recv_errors": self.recv_errors,
                   "budget_per_step": self.rx_per_step, "budget_per_s": self.rx_per_s},
            "tx": {"frames": sum(self.tx_by_type.values()), "by_type": dict(sorted(self.tx_by_type.items())),
                   "streams": {f"{GCS_SYSTEM_ID}:{VEHICLE_COMPONENT_ID}": self.vehicle.frames,
                               f"{GCS_SYSTEM_ID}:{FCS_COMPONENT_ID}": self.fcs.frames},
                   "send_errors": self.send_errors, "answers_dropped": self.requests.answers_dropped,
                   "events_dropped": self.events_dropped},
            "service_us": self.service_cost.summary_us(),
            "param_values_sent": self.param_values_sent,
            "param_sets_refused": self.requests.param_sets_refused,
            "commands": dict(sorted(self.requests.commands.items())),
            "events": self.events,
            "tlog_frames": self.tlog.frames_appended if self.tlog else 0,
            "tlog_dropped": self.tlog.frames_dropped if self.tlog else 0,
        }

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
        if self._sock.fileno() >= 0:
            self._sock.close()


def _cpu_s() -> float:
    t = os.times()
    return t.user + t.system


