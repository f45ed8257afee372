"""The MAVLink 2 edge shared by the flight computer and the plant simulator.

  dialect/hsv.xml   the project's messages (HSV_SENSOR, HSV_ACTUATOR, HSV_LINK_STATUS, HSV_LANE_STATUS,
                    HSV_XCH_STATE)
  dialect_loader    mavgen at first use -> load_dialect(), register_with_mavutil()
  codec             LinkEncoder, SensorReceiver, CommandReceiver, fcs_codec(), plant_codec()
  reasons           decode outcome codes (ACCEPTED, OTHER, rejections)
  mavlink_frame     frame layout, FrameEncoder (header, CRC, signature into one buffer)
  frame_verifier    FrameVerifier (framing, CRC, signature, sender, replay -> reason)
  crc_x25           x25_crc (MAVLink CRC-16/MCRF4XX via binascii)
  signing           SigningClock, signature (MAVLink 2 signing spec)
  key_file          write_key_file(), generate_key_file(), load_key_file(), key_id()
  replay_state      ReplayState, ReplayKeeper (replay protection across restarts, beside the key file)
  address           UdpAddress, parse_address(), signing_refusal() (loopback default, signing off it)
  endpoint          UdpEndpoint (non-blocking UDP, one preallocated receive buffer)
  socket_filter     attach_peer_only() (kernel BPF filter: only the peer's datagrams are queued)
  flood             FloodMonitor (per-source rates of unwanted datagrams, throttled warning)
  link_events       a link end's events: register_link_events(), tell_flood(), RejectReporter
  clock_sync        ClockSync (the peer's clock offset and drift from the link's own traffic)
  standard          heartbeat(), timesync_request(), timesync_reply() (standard MAVLink messages)
  parameters        PARAMS (the flight computer's read-only parameters, sent as PARAM_VALUE)
  telemetry         fcs_schema(), plant_schema(), run_blueprint() (what both processes publish)
  tlog_writer       TlogWriter (background .tlog)
  wire_units        SI <-> paper units and float32 quantisation (shared with the in-process runner)

Damaged frames for the link's tests are in tests/support/frame_faults.py; the codec's cost per message
is `python -m sim_bridge.tools.bench.codec`.

Importing this package sets MAVLINK20=1 (unless already set) before anything imports
pymavlink: otherwise mavutil starts in MAVLink 1 mode and, on the first MAVLink 2 frame,
switches dialect modules and silently drops a configured signing key.
"""
import os as _os

_os.environ.setdefault("MAVLINK20", "1")
