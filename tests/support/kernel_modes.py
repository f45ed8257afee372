"""Scenarios flown with a given kernel mode (the compiled law and plant, or the reference ones)."""
from __future__ import annotations


def with_kernels(name: str, kernels: str | None = None, **tables):
    """The scenario `name` with its [fcs] and [plant] tables extended by `tables` and, if given,
    `kernels` ("compiled" | "reference") for both the law and the plant (the file's other keys kept)."""
    from sim_bridge.tools.scenario import scenario_data, scenario_from_dict
    path, data = scenario_data(name)
    for key, extra in tables.items():
        if isinstance(extra, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **extra}
        elif extra is not None:
            data[key] = extra
    if kernels is not None:
        data["fcs"] = {**data.get("fcs", {}), "kernels": kernels}
        data["plant"] = {**data.get("plant", {}), "kernels": kernels}
    return scenario_from_dict(data, str(path))
