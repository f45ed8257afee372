"""The flight computer's parameter values (fcs.icd.parameters names), read from its configuration.

The fcs owns its parameters: it sends them to the plant as PARAM_VALUE (REAL32) once the link is up and
then one a second in turn, so a ground station on the plant's port reads what this flight computer
really flies with. Read-only: nothing here can change a gain.
"""
from __future__ import annotations

from fcs.icd.parameters import PARAMS
from fcs.law.config import ESTIMATORS, FcsConfig


def parameter_values(cfg: FcsConfig) -> tuple[float, ...]:
    """The value of every parameter of fcs.icd.parameters.PARAMS, in its order."""
    out = []
    for _name, path, _unit, _meaning in PARAMS:
        obj = cfg
        for part in path.split("."):
            obj = getattr(obj, part)
        out.append(float(ESTIMATORS.index(obj)) if path == "estimator" else float(obj))
    return tuple(out)


def parameter_list(cfg: FcsConfig) -> list[tuple[bytes, float, int, int]]:
    """(param_id, value, count, index) of every parameter: what each PARAM_VALUE carries."""
    values = parameter_values(cfg)
    n = len(PARAMS)
    return [(p[0].encode("ascii"), v, n, i) for i, (p, v) in enumerate(zip(PARAMS, values))]


def param_value_message(dialect, param: tuple[bytes, float, int, int]):
    """A fresh PARAM_VALUE (REAL32) of one entry of parameter_list (pymavlink keeps the packed bytes on a
    message object, so one is built per send and dropped)."""
    pid, value, count, index = param
    return dialect.MAVLink_param_value_message(pid, value, dialect.MAV_PARAM_TYPE_REAL32, count, index)
