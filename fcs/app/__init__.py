"""The flight-computer process (`fcs`): the law of fcs.law on the executive of fcs.runtime, behind the
MAVLink link of fcs.icd. Entry point: `fcs/app/main.py`; how its parts fit: docs/architecture.md.

  main                the process: options, start-up, the node, the loop, the summary
  options             FcsOptions (the command line, declared once, checked)
  startup             start-up marks (where a process's first command's time goes)
  node                FcsNode: the control cycle and the task table on its executive
  loops               lockstep (one cycle per sample) or real time (the pacer's cycles)
  pacer               real time: cycles start on fresh data, with a deadline on its own clock
  watchdog            CycleWatchdog: safe mode when the newest sample is older than the sensor timeout
  plant_link          the flight computer's end of the link: endpoint + codec
  recorder            the flight computer's own time history, preallocated
  checkpoint          warm restart: the law's state at 1 Hz, written atomically; `fcs --resume`
  deferred_telemetry  telemetry built after a warm restart has taken over
  standby             one lane of a redundant pair: its role, status and sync
  cross_channel       the cross-channel data link: the active lane's state to the standby
  parameters          the read-only parameter values the ground station reads
  telemetry           the flight computer's telemetry channels and events
"""
