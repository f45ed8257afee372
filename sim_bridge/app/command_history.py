"""The last commands by the step they are for, so that a slip's catch-up applies each in its own time.

Real time: a command computed for step c (the flight computer's cycle c) holds from step c on. When
the plant falls behind its grid and integrates several steps in one cycle, the commands that arrived
meanwhile include some for steps after the ones it is integrating now; the step being integrated gets
the newest command whose step is at most its own (a zero-order hold per step), not one computed
later. Fixed-size ring, no allocation per command.
"""
from __future__ import annotations

RING = 64   # commands kept: a slip longer than this many commands uses the oldest kept


class CommandHistory:
    """(step, elevator [rad], throttle) of the last RING commands, steps increasing."""

    __slots__ = ("_step", "_elev", "_thr", "_n")

    def __init__(self, elevator_rad: float, throttle: float) -> None:
        self._step = [-1] * RING
        self._elev = [elevator_rad] * RING
        self._thr = [throttle] * RING
        self._n = 0

    def push(self, step: int, elevator_rad: float, throttle: float) -> None:
        """A command for `step` (newer than every one pushed before)."""
        i = self._n % RING
        self._step[i], self._elev[i], self._thr[i] = step, elevator_rad, throttle
        self._n += 1

    def at(self, step: int) -> tuple[float, float]:
        """(elevator, throttle) that holds at `step`: the newest command for a step <= `step`; the
        oldest kept (or the initial one) if every kept command is for a later step."""
        n = self._n
        oldest = max(0, n - RING)
        for j in range(n - 1, oldest - 1, -1):
            i = j % RING
            if self._step[i] <= step:
                return self._elev[i], self._thr[i]
        i = n if n < RING else oldest % RING   # a slot never pushed still holds the initial command
        return self._elev[i], self._thr[i]
