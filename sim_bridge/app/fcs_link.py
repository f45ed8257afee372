"""The plant's end of the MAVLink link to the flight computer: endpoint + codec + the run's .tlog.

The plant listens on its port and learns the flight computer's address from the first authentic
message (it speaks first). `handle(n)` decodes one received datagram (in `ep.rx_buf`): an accepted
HSV_ACTUATOR lands in `cmd` and is passed to `on_command(cmd, rx_mono_ns)` (the node decides what to
do with it); authentic frames go to the .tlog; TIMESYNC requests are answered; the flight computer's
HEARTBEAT (its mode) and PARAM_VALUEs (its gains) are kept for the ground-station port.
`publish(sample)` sends a sensor sample; `send_message` any standard message. `drain()` reads at most
RX_PER_CYCLE datagrams per cycle (fcs.icd.endpoint); `restrict_to_peer(on)` lets the kernel admit the
flight computer's address only (the node does so while valid commands flow, fcs.icd.socket_filter);
`housekeeping()` (1 Hz) runs the flood watch (fcs.icd.flood) and hands the replay state to its writer.
The in-process closed loop has an in-memory link with the same attributes (sim_bridge.tools.inprocess_loop).
"""
from __future__ import annotations

from fcs.icd import reasons as R
from fcs.icd.codec import plant_codec
from fcs.icd.endpoint import DatagramRates, UdpEndpoint
from fcs.icd.flood import FloodMonitor
from fcs.icd.signing import NEW_STREAM_WINDOW_10US
from fcs.icd.standard import timesync_reply
from fcs.icd.tlog_writer import TlogWriter
from fcs.law.records import ActuatorCommand
from fcs.runtime.executive.clock import monotonic_ns
from fcs.runtime.executive.histogram import LatencyHistogram
from sim_bridge.app.gcs.params import ParamTable


class FcsLink:
    """UDP from/to the flight computer; every frame sent or accepted into the tlog (if any)."""

    def __init__(self, key: bytes, bind: tuple[str, int], tlog_path: str | None = None, log=None) -> None:
        self.log = log or (lambda msg: None)
        self.replays_before_connect = 0
        self.enc, self.rx = plant_codec(key)
        self.d = self.rx.dialect
        self.ep = UdpEndpoint(bind[1], host=bind[0], rx_timestamps=True, what="sim-bridge --bind")
        self.tlog = TlogWriter(tlog_path) if tlog_path else None
        self.cmd = ActuatorCommand()
        self.on_command = None          # callback(cmd, rx_mono_ns) for each accepted command
        self.connected = False          # an authentic message from the flight computer has arrived
        self.latency = LatencyHistogram(n_bins=5000, bin_ns=1000)
        self.last_latency_ns = 0
        self._latency_pending = False   # note_latency's figure, not yet in the histogram
        self.resends = 0
        self.fcs_mode = -1              # custom_mode of the flight computer's last HEARTBEAT (-1: none yet)
        self.fcs_heartbeat_ns = 0       # when it came [ns, CLOCK_MONOTONIC]
        self.params = ParamTable()      # the flight computer's gains, as it sent them (PARAM_VALUE)
        self.rates = DatagramRates(self.ep)     # rx/tx rates, updated by the node's periodic task
        self.flood = FloodMonitor(self.ep)      # unwanted datagrams per second, updated at 1 Hz
        self.replay = None                      # fcs.icd.replay_state.ReplayKeeper (set by the process)
        self.counts = self.rx.counts            # datagrams by reason code (fcs.icd.reasons)

    @property
    def kernel_drops(self) -> int:
        return self.ep.kernel_drops

    def restrict_to_peer(self, on: bool) -> bool:
        """Kernel filter: the flight computer's address only (on), or every source (off: a restarted
        flight computer on a new address must be heard). A system call on a change only."""
        return self.ep.restrict_to_peer(on)

    def handle(self, n: int) -> int:
        """Decode one datagram of length n; authentic ones adopt the peer, go to the tlog and are handled."""
        r = self.rx.decode(self.ep.rx_buf, n, self.cmd)
        if R.is_authentic(r):
            self.ep.adopt_source()
            self.connected = True
            if self.tlog is not None:
                self.tlog.append(memoryview(self.ep.rx_buf)[:n])
            if r == R.ACCEPTED:
                if self.on_command is not None:
                    self.on_command(self.cmd, self.ep.rx_mono_ns)
            else:
                self._other()
        elif r == R.REPLAY and not self.connected:
            self._replay_before_connect(n)
        return r

    def _replay_before_connect(self, n: int) -> None:
        """A frame signed with the run's key but old, before the flight computer connected: an earlier
        run's, or a flight computer whose wall clock (the signing clock) is behind ours. Said once."""
        self.replays_before_connect += 1
        if self.replays_before_connect != 1:
            return
        buf = self.ep.rx_buf
        ts = int.from_bytes(buf[n - 12:n - 6], "little")
        v = self.rx.verifier
        behind_s = (max(v.floor_10us, v.clock.now_10us() - NEW_STREAM_WINDOW_10US) - ts) / 1e5
        src = self.ep.last_source
        self.log(f"refused a frame from {src[0]}:{src[1]} signed with this key {behind_s:.1f} s before this plant "
                 f"started (a replay). If it is the flight computer, its wall clock is behind this machine's: "
                 f"set the clocks (chrony, `timedatectl set-ntp true`) and start it again (docs/two-machines.md)")

    def _other(self) -> None:
        msg = self.rx.other_message()
        kind = msg.get_type() if msg is not None else ""
        if kind == "TIMESYNC" and msg.tc1 == 0:
            self._send(self.enc.encode_message(timesync_reply(self.d, msg, self.ep.rx_mono_ns)))
        elif kind == "HEARTBEAT":
            self.fcs_mode, self.fcs_heartbeat_ns = msg.custom_mode, monotonic_ns()
        elif kind == "PARAM_VALUE":
            self.params.set_value(msg.param_id, msg.param_value)

    def drain(self) -> None:
        """Handle what is pending now, at most RX_PER_CYCLE datagrams (the rest waits for the next cycle)."""
        self.ep.drain(self.handle)

    def housekeeping(self) -> int:
        """1 Hz: datagram rates, the replay state to its writer; returns the flood watch's verdict
        (fcs.icd.flood)."""
        self.rates.update(1.0)
        if self.replay is not None:
            self.replay.capture()
        return self.flood.update()

    def record_latency(self, cmd: ActuatorCommand, rx_mono_ns: int) -> None:
        """Sensor-to-actuator latency of `cmd`: its arrival minus the stamp of the sample it answers."""
        self.note_latency(cmd, rx_mono_ns)
        self.flush_latency()

    def note_latency(self, cmd: ActuatorCommand, rx_mono_ns: int) -> None:
        """record_latency in two halves (lockstep): the figure now, its histogram entry at
        `flush_latency()`, once the next sample is out (off the command-to-sample path)."""
        self.last_latency_ns = rx_mono_ns - cmd.stamp_ns
        self._latency_pending = True

    def flush_latency(self) -> None:
        if self._latency_pending:
            self._latency_pending = False
            self.latency.record(self.last_latency_ns)

    def _send(self, frame) -> None:
        self.ep.send(frame)
        if self.tlog is not None:
            self.tlog.append(frame)

    def publish(self, sample) -> None:
        """Send a sensor sample, stamped now (CLOCK_MONOTONIC)."""
        sample.stamp_ns = monotonic_ns()
        self._send(self.enc.encode_sensor(sample))

    def resend(self, sample) -> None:
        """The same sample again, freshly signed (lockstep: its command did not come)."""
        self.resends += 1
        self._send(self.enc.encode_sensor(sample))

    def send_message(self, msg) -> None:
        self._send(self.enc.encode_message(msg))

    def summary(self) -> dict:
        return {
            "resends": self.resends,
            "latency_us": self.latency.summary_us(),
            "rejects": {k: v for k, v in R.counts_by_name(self.rx.counts).items() if v},
            "steps_skipped_by_fcs_commands": self.rx.steps_skipped,
            "datagrams_in": self.ep.datagrams_in,
            "datagrams_out": self.ep.datagrams_out,
            "peer_changes": self.ep.peer_changes,
            "replays_before_connect": self.replays_before_connect,
            "tlog_frames": self.tlog.frames_appended if self.tlog else 0,
            "tlog_dropped": self.tlog.frames_dropped if self.tlog else 0,
            "socket": self.ep.summary(),
            "flood": self.flood.summary(),
            "replay_state": self.replay.summary() if self.replay is not None else None,
        }

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
        self.ep.close()
