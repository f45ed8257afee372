"""The events of one end of the HIL link, the same at both ends: its flood watch and its rejects.

One component, two instances (F Prime): the fcs's link (fcs.runtime.event_ids.FCS_LINK) and the
plant's (PLANT_LINK), each with its own block of codes. Offsets in a block:

  0                 FLOOD      unwanted datagrams per second at the port (fcs.icd.flood), throttled there
  1                 FLOOD_OVER the flood is over; value: its peak [1/s]
  REJECTS + reason  datagrams rejected for that reason (fcs.icd.reasons) since the last report

`register_link_events` puts them into a process's table (`process_event_table` builds one: the defaults,
the process's own entries, its link's), `tell_flood` turns the flood watch's verdict
into an event and a log line (1 Hz), `RejectReporter` turns growing reject counters into events (10 Hz).
All of it runs off the 1 kHz path.
"""
from __future__ import annotations

from fcs.icd import reasons as R
from fcs.icd.flood import FLOOD_END, FLOOD_ONGOING, FLOOD_START
from fcs.runtime.event_ids import EventIds
from fcs.runtime.telemetry.events import EventTable, default_event_table

FLOOD = 0
FLOOD_OVER = 1
REJECTS = 20      # + reason code (fewer than 80 reasons fit the block)


def register_link_events(table: EventTable, ids: EventIds, side: str) -> None:
    """The link's events of one process ('fcs' or 'plant') into its table, in the block `ids`."""
    table.register(ids.code(FLOOD), "WARN", f"{side}: flood at its port, {{value:.0f}} unwanted datagrams/s "
                                            "(dropped by the kernel or read within the budget)")
    table.register(ids.code(FLOOD_OVER), "INFO", f"{side}: flood at its port over (peak {{value:.0f}}/s)")
    for code, name in enumerate(R.REASON_NAMES):
        if code >= R.FIRST_REJECT:
            table.register(ids.code(REJECTS + code), "WARN", f"{side} link: {{ivalue}} datagrams rejected ({name})")


def process_event_table(entries, link: EventIds, side: str) -> EventTable:
    """A process's table: the defaults, its own (code, level, format) entries and its link's events."""
    table = default_event_table()
    for code, level, fmt in entries:
        table.register(code, level, fmt)
    register_link_events(table, link, side)
    return table


def tell_flood(verdict: int, flood, ids: EventIds, event, log, port: str) -> None:
    """The flood watch's verdict (fcs.icd.flood.FloodMonitor.update) -> event and log line about `port`."""
    if verdict == FLOOD_START or verdict == FLOOD_ONGOING:
        event(ids.code(FLOOD), flood.unwanted_hz)
        log(f"flood at {port}: {flood.describe()}")
    elif verdict == FLOOD_END:
        event(ids.code(FLOOD_OVER), flood.peak_hz)
        log(f"flood at {port} over (peak {flood.peak_hz:.0f}/s)")


class RejectReporter:
    """Turns growing reject counters (by reason) into events, at the caller's rate (off the 1 kHz path)."""

    def __init__(self, counts, ids: EventIds, event) -> None:
        self.counts, self.event = counts, event
        self.base = ids.code(REJECTS)
        self.seen = [0] * R.N_REASONS

    def report(self) -> None:
        counts, seen = self.counts, self.seen
        for code in range(R.FIRST_REJECT, R.N_REASONS):
            n = int(counts[code])
            if n != seen[code]:
                self.event(self.base + code, n - seen[code])
                seen[code] = n
