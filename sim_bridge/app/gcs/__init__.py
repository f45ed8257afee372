"""The plant's ground-station port: a read-only vehicle for MAVProxy / QGroundControl.

  port              GcsPort: the port, its three parts joined (receiving, sending, events)
  options           the sim-bridge --gcs-* options, their checks, gcs_key(), port_from_options()
  status            VehicleStatus (what the port knows of the vehicle) and the mode design
  messages          GcsMessages: ATTITUDE, VFR_HUD, GLOBAL_POSITION_INT, the plant node's decimated stream
  vehicle_messages  VehicleMessages: the port's messages built from a VehicleStatus (paper units in)
  frames            GcsFrameReader (checks what a ground station sends), GcsStream (one sequence each)
  receiver          GcsReceiver: its own socket, read within a budget, kernel drops counted
  transmitter       GcsTransmitter: the streams spread over the period, a few frames per call
  requests          GcsRequests: what a ground station asks and the read-only answers
  params            ParamTable: the flight computer's gains as read-only MAVLink parameters
  events            GcsEvents: changes of the vehicle's status -> STATUSTEXT
"""
