"""Scenarios flown with a given kernel mode (the compiled law and plant, or the reference ones)."""
from __future__ import annotations

from sim_bridge.tools.scenario import load_scenario_with as with_kernels   # noqa: F401 (the tests' name)
