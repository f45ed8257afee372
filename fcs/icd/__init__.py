"""The MAVLink 2 edge shared by the flight computer and the plant simulator.

  dialect/hsv.xml   the project's messages (HSV_SENSOR, HSV_ACTUATOR, HSV_LINK_STATUS)
  dialect_loader    mavgen at first use -> load_dialect(), register_with_mavutil()
  codec             LinkEncoder, SensorReceiver, CommandReceiver, fcs_codec(), plant_codec()
  reasons           decode outcome codes (ACCEPTED, OTHER, rejections)
  bounds            SensorBounds, CommandBounds (physical plausibility, SI units)
  mavlink_frame     frame layout, FrameEncoder (header, CRC, signature into one buffer)
  frame_verifier    FrameVerifier (framing, CRC, signature, sender, replay -> reason)
  crc_x25           x25_crc (MAVLink CRC-16/MCRF4XX via binascii)
  signing           SigningClock, signature (MAVLink 2 signing spec)
  key_file          generate_key_file(), load_key_file()
  frame_faults      deliberately damaged frames (fault injection, tests)
  codec_benchmark   `python -m sim_bridge.tools.bench.codec`: median cost per message
  endpoint          UdpEndpoint (non-blocking, 127.0.0.1)
  tlog_writer       TlogWriter (background .tlog)
  wire_units        SI <-> paper units and float32 quantisation (shared with the in-process runner)

Importing this package sets MAVLINK20=1 (unless already set) before anything imports
pymavlink: otherwise mavutil starts in MAVLink 1 mode and, on the first MAVLink 2 frame,
switches dialect modules and silently drops a configured signing key.
"""
import os as _os

_os.environ.setdefault("MAVLINK20", "1")
