"""`hsv scenarios`: list the built-in scenarios."""
from __future__ import annotations

from sim_bridge.tools.scenario import builtin_names, load_scenario

HELP = "List the built-in scenarios (the paper's figures 2-7 and the real-airframe set real-*)."


def add_arguments(p) -> None:
    pass


def main(args) -> int:
    for name in builtin_names():
        sc = load_scenario(name)
        print(f"{name:12s} {sc.duration_s:5.0f} s  plant {sc.plant_preset:12s} estimator {sc.fcs.estimator:9s} "
              f"sensors {sc.sensor_preset:9s} actuators {sc.actuator_preset:9s} {sc.description}")
    return 0
