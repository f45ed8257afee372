"""The plant-simulator process (`sim-bridge`): the vehicle hardware stand-in of the HIL link, the model
of sim_bridge.plant on the executive of fcs.runtime. Entry point: `sim_bridge/app/main.py`; how its
parts fit: docs/architecture.md.

  main             the process: options, the node, the loop, the summary
  options          PlantOptions (the command line, declared once, checked)
  node             PlantNode: the vehicle's cycle and its task table on the executive
  loops            lockstep (deterministic) or real time (the wall clock)
  fcs_link         the plant's end of the link to the flight computer: endpoint + codec + .tlog
  lane_links       the link to a redundant pair of flight computers on one UDP port
  lanes            LaneArbiter: which lane's commands the vehicle applies
  failsafe         CommandFailsafe: HOLD, then TRIM, when commands stop
  command_history  the last commands by step, so a slip's catch-up applies each in its own time
  history          the plant's time history, preallocated
  telemetry        the true vehicle's and the link's telemetry channels and events
  gcs              the ground-station port (a package: MAVProxy, QGroundControl, mavlogdump)
"""
