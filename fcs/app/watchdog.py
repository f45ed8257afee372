"""Real time: the flight computer watches itself, so it never acts on state older than its sensor timeout.

Three checks, each one comparison per control cycle (fcs.app.node calls them; nothing allocated):
  stall          the executive's ticker skips the ticks it missed, so a cycle that starts more than
                 `limit_ticks` periods after the previous one means the process did not run for
                 that long (stopped, starved, swapped out): everything it holds is that old;
  stale sample   a sample more than `limit_ticks` steps behind the tick (what waited in the socket
                 during a stall) is not acted on;
  overdue cycle  a cycle whose command would leave more than `limit_ns` after the cycle started
                 (the process was stopped inside the control task): the command is not sent.
The node answers the first two with safe mode (commands held by the plant, adaptation frozen) and
leaves it on the next fresh sample, re-seeding the observer from it; the third suppresses the
command (counted). The limit is the sensor timeout (--sensor-timeout-ms, 20 ms = 20 ticks at 1 kHz):
a sample older than that is as good as none. `last_fresh_ns` feeds the sensor-silence check, so
stale samples do not count as the plant being heard.
"""
from __future__ import annotations


class CycleWatchdog:
    __slots__ = ("period_ns", "limit_ns", "limit_ticks", "last_tick", "cycle_start_ns", "last_fresh_ns",
                 "stalls", "longest_stall_ticks", "stale_samples", "suppressed_commands")

    def __init__(self, period_ns: int, limit_ns: int) -> None:
        self.period_ns = int(period_ns)
        self.limit_ns = int(limit_ns)
        self.limit_ticks = max(1, self.limit_ns // self.period_ns)
        self.last_tick = -1
        self.cycle_start_ns = 0
        self.last_fresh_ns = 0          # when the last fresh sample was taken [ns, CLOCK_MONOTONIC]
        self.stalls = 0
        self.longest_stall_ticks = 0
        self.stale_samples = 0
        self.suppressed_commands = 0

    def cycle(self, tick: int, now_ns: int) -> int:
        """A control cycle starts: the ticks since the previous one if that is a stall, else 0."""
        last = self.last_tick
        self.last_tick = tick
        self.cycle_start_ns = now_ns
        if last < 0:
            self.last_fresh_ns = now_ns  # armed: silence is measured from the first cycle
            return 0
        gap = tick - last
        if gap <= self.limit_ticks:
            return 0
        self.stalls += 1
        if gap > self.longest_stall_ticks:
            self.longest_stall_ticks = gap
        return gap

    def fresh(self, step: int, tick: int, now_ns: int) -> bool:
        """Is sample `step` recent enough to act on at `tick`? Counted if not."""
        if tick - step > self.limit_ticks:
            self.stale_samples += 1
            return False
        self.last_fresh_ns = now_ns
        return True

    def overdue(self, now_ns: int) -> bool:
        """Has this cycle run so long that its command would be stale? Counted if so."""
        if now_ns - self.cycle_start_ns > self.limit_ns:
            self.suppressed_commands += 1
            return True
        return False

    def summary(self) -> dict:
        return {"limit_ms": self.limit_ns / 1e6, "stalls": self.stalls,
                "longest_stall_ms": self.longest_stall_ticks * self.period_ns / 1e6,
                "stale_samples_not_used": self.stale_samples, "commands_suppressed": self.suppressed_commands}
