"""The flight computer's gains as read-only MAVLink parameters of the ground-station port.

Source: the flight computer itself. It sends every parameter of fcs.icd.parameters.PARAMS as
PARAM_VALUE on the signed HIL link (fcs.app.parameters); the plant's link stores each in this table
(`set_value`), and the ground-station port answers PARAM_REQUEST_LIST / _READ from it: the values are
what the running flight computer flies with, whatever file each process was started with. A
parameter not received yet reads NaN. Nothing here can change a gain: PARAM_SET is refused
(requests.py). Every value goes out as MAV_PARAM_TYPE_REAL32; names are at most 16 characters.
"""
from __future__ import annotations

import math

from fcs.icd.parameters import NAMES


class ParamTable:
    """(name, value) table with lookups by index and by name; values arrive from the flight computer."""

    def __init__(self) -> None:
        self.names: tuple[str, ...] = NAMES
        self.values: list[float] = [math.nan] * len(NAMES)
        self.ids: tuple[bytes, ...] = tuple(n.encode("ascii") for n in self.names)
        self._index = {n: i for i, n in enumerate(self.names)}
        self.received = 0             # PARAM_VALUE messages taken from the flight computer

    @classmethod
    def from_values(cls, values) -> "ParamTable":
        t = cls()
        for i, v in enumerate(values):
            t.values[i] = float(v)
        return t

    def set_value(self, name: str, value: float) -> bool:
        """The flight computer's value of `name` (False, and ignored, for a name not in the table)."""
        i = self._index.get(name)
        if i is None:
            return False
        self.values[i] = float(value)
        self.received += 1
        return True

    def __len__(self) -> int:
        return len(self.names)

    def index_of(self, name: str) -> int:
        """Index of a parameter name (case-insensitive, as MAVProxy upper-cases), or -1."""
        return self._index.get(name.upper(), -1)
