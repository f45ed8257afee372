"""Event identities: each component's event codes in a block of its own (F Prime's ID bases).

A component defines each of its codes once, in its own module, as an offset into its block
(`FCS_NODE.code(0)`); the blocks are chosen here and only here, so two components never share a code
and a code says which component told it (`component_of(code)`). The blocks are checked when this module
is imported (a block must not overlap another).

  base   component                codes defined in
  100    executive                fcs.runtime.executive.events (the warning ring's records)
  200    telemetry defaults       fcs.runtime.telemetry.events (default_event_table)
  300    fcs node                 fcs.app.node
  400    fcs scenario steps       fcs.app.telemetry
  500    fcs lane (standby)       fcs.app.standby
  600    fcs link                 fcs.icd.link_events (flood watch, one code per reject reason)
  700    plant node               sim_bridge.app.node
  800    plant lanes              sim_bridge.app.lane_links (the arbiter of a redundant pair)
  900    plant link               fcs.icd.link_events
  1000   ground-station port      reserved (sim_bridge.app.gcs tells STATUSTEXT texts, no codes yet)

The numbers stay inside a process: the drain process renders every event to text with its process's
table (fcs.runtime.telemetry.events.EventTable) before it reaches the .rrd, and no MAVLink message of
the dialect carries one. tests/fcs/app/test_event_tables.py builds every table and checks every code.
"""
from __future__ import annotations

from dataclasses import dataclass

BLOCK_SIZE = 100


@dataclass(frozen=True)
class EventIds:
    """One component's block of event codes: base .. base + size - 1."""

    component: str
    base: int
    defined_in: tuple[str, ...] = ()   # the modules that define its codes (EV_* names), for the test
    size: int = BLOCK_SIZE

    def code(self, offset: int) -> int:
        """The component's code number `offset` (0 .. size - 1)."""
        if not 0 <= offset < self.size:
            raise ValueError(f"{self.component}: event offset {offset} outside 0..{self.size - 1}")
        return self.base + offset

    def __contains__(self, code: object) -> bool:
        return isinstance(code, int) and self.base <= code < self.base + self.size


EXECUTIVE = EventIds("executive", 100, ("fcs.runtime.executive.events",))
TELEMETRY = EventIds("telemetry defaults", 200, ("fcs.runtime.telemetry.events",))
FCS_NODE = EventIds("fcs node", 300, ("fcs.app.node",))
FCS_SCENARIO = EventIds("fcs scenario steps", 400, ("fcs.app.telemetry",))
FCS_LANE = EventIds("fcs lane (standby)", 500, ("fcs.app.standby",))
FCS_LINK = EventIds("fcs link", 600)
PLANT_NODE = EventIds("plant node", 700, ("sim_bridge.app.node",))
PLANT_LANES = EventIds("plant lanes", 800, ("sim_bridge.app.lane_links",))
PLANT_LINK = EventIds("plant link", 900)
GROUND_STATION = EventIds("ground-station port (reserved)", 1000)

COMPONENTS: tuple[EventIds, ...] = (EXECUTIVE, TELEMETRY, FCS_NODE, FCS_SCENARIO, FCS_LANE, FCS_LINK,
                                    PLANT_NODE, PLANT_LANES, PLANT_LINK, GROUND_STATION)


def check_blocks(components: tuple[EventIds, ...]) -> None:
    """ValueError unless every block starts at 1 or more and no two blocks overlap."""
    spans = sorted((c.base, c.base + c.size, c.component) for c in components)
    for (start, end, name), (next_start, _, next_name) in zip(spans, spans[1:]):
        if next_start < end:
            raise ValueError(f"event blocks overlap: {name} [{start}, {end}) and {next_name} from {next_start}")
    if spans and spans[0][0] < 1:
        raise ValueError(f"event block of {spans[0][2]} starts at {spans[0][0]}: codes start at 1")


def component_of(code: int) -> EventIds | None:
    """The component whose block holds `code` (None: no component's)."""
    for c in COMPONENTS:
        if code in c:
            return c
    return None


check_blocks(COMPONENTS)
