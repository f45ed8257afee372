"""Seeded UDP fault-injection proxy between the flight computer and the plant (127.0.0.1 only).

Public API: ``parse_fault_spec`` / ``FaultSpec`` / ``LinkFaults`` (spec), ``FaultProxy`` (in-process
proxy), ``FaultProxyProcess`` (runs ``python -m sim_bridge.tools.faults`` as a child process).
"""

from sim_bridge.tools.faults.process_launcher import FaultProxyProcess
from sim_bridge.tools.faults.proxy import FaultProxy
from sim_bridge.tools.faults.spec import FaultSpec, FaultSpecError, LinkFaults, format_fault_spec, parse_fault_spec

__all__ = [
    "FaultProxy", "FaultProxyProcess", "FaultSpec", "FaultSpecError", "LinkFaults",
    "format_fault_spec", "parse_fault_spec",
]
