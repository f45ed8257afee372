<?xml version="1.0"?>
<!-- Hypersonic-vehicle HIL testbed dialect: flight computer (fcs) <-> plant simulator (sim_bridge).
     Message ids 51900-51904 collide with nothing in pymavlink's all.xml (tests/fcs/icd/test_dialect.py).
     Every float is float32 (altitude float64) in SI units (m, m/s, rad, rad/s); the flight computer converts to the
     paper's units in fcs/icd/wire_units.py. Never hand-edit generated code: edit this file.
     No message here carries an event code: events leave a process as text (STATUSTEXT of the ground-station
     port, TextLog rows of the .rrd). The codes, one block per component, are in fcs/runtime/event_ids.py. -->
<mavlink>
  <include>common.xml</include>
  <messages>
    <message id="51900" name="HSV_SENSOR">
      <description>Plant to flight computer, 1 kHz: one sensor sample of the longitudinal state (SI units, float32).</description>
      <field type="uint64_t" name="time_usec" units="us">Plant simulated time of the sample, us.</field>
      <field type="uint64_t" name="stamp_ns" units="ns">Plant monotonic clock when the sample was sent, ns (echoed back in HSV_ACTUATOR for latency).</field>
      <field type="uint32_t" name="step">Plant sample counter (strictly increasing within a run), dimensionless.</field>
      <field type="float" name="airspeed" units="m/s">True airspeed V, m/s.</field>
      <field type="double" name="altitude" units="m">Altitude h (float64: a float32 step at 33.5 km is 3.9 mm, too coarse for the observer; see fcs/icd/wire_units.py), m.</field>
      <field type="float" name="pitch_rate" units="rad/s">Pitch rate q, rad/s.</field>
      <field type="float" name="flight_path_angle" units="rad">Flight-path angle gamma, rad.</field>
      <field type="float" name="angle_of_attack" units="rad">Angle of attack alpha, rad.</field>
      <field type="float" name="pitch" units="rad">Pitch angle theta, rad.</field>
      <field type="float" name="elevator_applied" units="rad">Elevator deflection the actuator holds (position feedback, after any failsafe), rad.</field>
      <field type="float" name="throttle_applied">Throttle command the engine is given (after any failsafe), fraction, dimensionless.</field>
      <field type="uint16_t" name="valid" display="bitmask">Bitmask of measured channels (fcs/law/records.py VALID_*): bit0 V, bit1 h, bit2 gamma, bit3 alpha, bit4 q, bit5 theta; dimensionless.</field>
      <field type="uint8_t" name="plant_flags" display="bitmask">Plant status flags (sim_bridge-defined), dimensionless.</field>
    </message>
    <message id="51901" name="HSV_ACTUATOR">
      <description>Flight computer to plant, 1 kHz: actuator command answering one HSV_SENSOR sample (SI units, float32).</description>
      <field type="uint64_t" name="time_usec" units="us">Echo of HSV_SENSOR.time_usec of the answered sample, us.</field>
      <field type="uint64_t" name="stamp_ns" units="ns">Echo of HSV_SENSOR.stamp_ns of the answered sample, ns.</field>
      <field type="uint32_t" name="step">Echo of HSV_SENSOR.step of the answered sample, dimensionless.</field>
      <field type="float" name="elevator" units="rad">Elevator deflection command deltaE, rad.</field>
      <field type="float" name="throttle">Throttle setting command beta_c, fraction (trim 0.1762), dimensionless.</field>
      <field type="uint8_t" name="mode">Flight computer mode (fcs/law/records.py MODE_*): 0 normal, 1 safe; dimensionless.</field>
      <field type="uint8_t" name="flags" display="bitmask">Flight computer flags (fcs-defined), dimensionless.</field>
    </message>
    <message id="51902" name="HSV_LINK_STATUS">
      <description>Either direction, about 1 Hz: link health counters of the sender since it started.</description>
      <field type="uint64_t" name="uptime_usec" units="us">Sender monotonic time since its link started, us.</field>
      <field type="uint32_t" name="datagrams_in">UDP datagrams received, dimensionless count.</field>
      <field type="uint32_t" name="datagrams_out">UDP datagrams sent, dimensionless count.</field>
      <field type="uint32_t" name="steps_skipped">Sample steps never received (gaps in the step counter), dimensionless count.</field>
      <field type="uint32_t" name="tlog_dropped">Frames dropped by the telemetry-log ring because it was full, dimensionless count.</field>
      <field type="uint32_t[24]" name="decode_counts">Datagrams by decode outcome; index = reason code of fcs/icd/reasons.py (0 accepted, 1 other, 2.. rejections), dimensionless counts.</field>
    </message>
    <message id="51903" name="HSV_LANE_STATUS">
      <description>Flight computer lane to plant, 50 Hz (every 20 steps in lockstep): the lane's role as the plant's last sample gave it, and how far its law has run; the plant's liveness check of a standby and (lockstep) its flow control.</description>
      <field type="uint32_t" name="step">Last sensor sample step the lane's law ran on, dimensionless.</field>
      <field type="uint32_t" name="sync_step">Step of the last cross-channel state the lane applied (4294967295: none), dimensionless.</field>
      <field type="uint32_t" name="withheld">Commands the lane computed but did not send (it was not the active lane), dimensionless count.</field>
      <field type="uint32_t" name="steps_skipped">Sample steps the lane never received (lockstep: not in step bit for bit if not 0), dimensionless count.</field>
      <field type="uint8_t" name="lane">Lane of the sender: 0 primary (A), 1 standby (B), dimensionless.</field>
      <field type="uint8_t" name="active">1 if the plant's last sample said this lane commands, else 0, dimensionless.</field>
    </message>
    <message id="51904" name="HSV_XCH_STATE">
      <description>Cross-channel data link, active lane to standby lane (not through the plant): one chunk of the active lane's flight-law state (FlightComputer.state(), float64 values in a layout both lanes derive from the same configuration), so that the standby's adaptive state stays equal in real time.</description>
      <field type="uint32_t" name="step">Sensor sample step after which the state was taken, dimensionless.</field>
      <field type="uint32_t" name="layout">CRC-32 of the state layout (names and shapes), dimensionless.</field>
      <field type="uint16_t" name="snapshot">Snapshot counter of the sender, dimensionless.</field>
      <field type="uint16_t" name="total_len">Length of the whole state in bytes, dimensionless count.</field>
      <field type="uint8_t" name="chunk">Index of this chunk, dimensionless.</field>
      <field type="uint8_t" name="n_chunks">Chunks of this snapshot, dimensionless count.</field>
      <field type="uint8_t[236]" name="data">The state bytes of this chunk (the last one zero-padded), dimensionless.</field>
    </message>
  </messages>
</mavlink>
