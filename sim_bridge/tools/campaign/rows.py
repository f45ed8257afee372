"""The results-table row of one run: run, seed, every dispersed value, every metric, pass per
criterion (empty where a criterion's `when` leaves the run out), overall pass, error, and where and how
fast it ran (sim_bridge.tools.campaign.store writes it)."""
from __future__ import annotations

from sim_bridge.tools.campaign.run_metrics import KNOWN_METRICS
from sim_bridge.tools.campaign.spec import CampaignSpec


def column_types(spec: CampaignSpec) -> dict[str, str]:
    types = {"run": "int", "seed": "int", "pass": "bool", "error": "str", "wall_s": "number",
             "flight_wall_s": "number", "cpu_s": "number", "worker": "str", "worker_pid": "int", **KNOWN_METRICS}
    for d in spec.dispersions:
        if d.kind == "integer":
            kind = "int"
        elif d.kind == "choice":
            v = d.params["values"][0]
            kind = "bool" if isinstance(v, bool) else "str" if isinstance(v, str) else \
                "number" if isinstance(v, float) else "int"
        else:
            kind = "number"
        for col in d.columns():
            types[col] = kind
    for c in spec.criteria:
        types[c.column] = "bool"
    return types


def make_row(spec: CampaignSpec, index: int, seed: int, values: dict, result: dict) -> dict:
    """The results-table row of one run (fixed columns first, then dispersed values, metrics, passes)."""
    m = result.get("metrics") or {}
    error = result.get("error")
    row = {"run": index, "seed": seed, **values}
    row.update({k: m.get(k) for k in KNOWN_METRICS})
    row.update({k: v for k, v in m.items() if k not in KNOWN_METRICS and isinstance(v, (bool, int, float, str))})
    passes = [c.passed(m) if not error else False for c in spec.criteria]   # None: the criterion does not apply
    for c, ok in zip(spec.criteria, passes):
        row[c.column] = None if ok is None else bool(ok)
    row["pass"] = all(ok is not False for ok in passes) and not error
    row["error"] = error
    row["wall_s"] = result.get("task_wall_s")
    row["flight_wall_s"] = result.get("flight_wall_s")
    row["cpu_s"] = result.get("cpu_s")
    row["worker"] = result.get("worker")
    row["worker_pid"] = result.get("worker_pid")
    return row
