"""Event identities (fcs.runtime.event_ids): every table builds, every code lies in its component's block.

Builds every event table (the defaults, the fcs process's, the plant process's: a code registered twice
raises), reads every component's EV_* definitions from its modules' source, and fails on a duplicate
code, a code outside its component's block, a table holding another process's codes, a code defined but
never rendered, or an EV_* code defined in a module the block table does not name. Fast, no processes.
"""
from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

from fcs.app.node import TO_TELEMETRY
from fcs.app.telemetry import fcs_event_table
from fcs.icd import reasons as R
from fcs.icd.link_events import FLOOD, FLOOD_OVER, REJECTS, process_event_table
from fcs.runtime import event_ids as I
from fcs.runtime.telemetry.events import default_event_table
from sim_bridge.app.telemetry import plant_event_table

ROOT = Path(__file__).resolve().parents[3]
FCS_BLOCKS = (I.EXECUTIVE, I.TELEMETRY, I.FCS_NODE, I.FCS_SCENARIO, I.FCS_LANE, I.FCS_LINK)
PLANT_BLOCKS = (I.TELEMETRY, I.PLANT_NODE, I.PLANT_LANES, I.PLANT_LINK)


def _top_level_ev_names(path: Path) -> list[str]:
    """The EV_* names a module assigns at its top level (its own definitions, not its imports)."""
    names = []
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        names += [t.id for t in targets if isinstance(t, ast.Name) and t.id.startswith("EV_")]
    return names


def _module_path(name: str) -> Path:
    return ROOT / (name.replace(".", "/") + ".py")


def _definitions() -> list[tuple[I.EventIds, str, int]]:
    """(component, 'module.NAME', code) of every code each component's modules define."""
    out = []
    for comp in I.COMPONENTS:
        for modname in comp.defined_in:
            module = importlib.import_module(modname)
            out += [(comp, f"{modname}.{n}", getattr(module, n)) for n in _top_level_ev_names(_module_path(modname))]
    return out


def _link_codes(ids: I.EventIds) -> set[int]:
    return {ids.code(FLOOD), ids.code(FLOOD_OVER)} | {ids.code(REJECTS + c) for c in range(R.FIRST_REJECT, R.N_REASONS)}


def test_every_table_builds_and_holds_only_its_own_process_codes():
    tables = {"defaults": (default_event_table(), (I.TELEMETRY,)),
              "fcs": (fcs_event_table(), FCS_BLOCKS), "plant": (plant_event_table(), PLANT_BLOCKS)}
    for name, (table, blocks) in tables.items():
        stray = [c for c in table.codes() if not any(c in b for b in blocks)]
        assert not stray, f"the {name} table holds codes outside its components' blocks: {stray}"
    assert _link_codes(I.FCS_LINK) <= set(tables["fcs"][0].codes())
    assert _link_codes(I.PLANT_LINK) <= set(tables["plant"][0].codes())


def test_every_code_is_defined_once_inside_its_component_block_and_rendered():
    defs = _definitions()
    assert len(defs) >= 25, defs      # every component's modules were read
    outside = [(c.component, where, code) for c, where, code in defs if code not in c]
    assert not outside, f"codes outside their component's block: {outside}"
    by_code: dict[int, list[str]] = {}
    for _, where, code in defs:
        by_code.setdefault(code, []).append(where)
    assert not {c: w for c, w in by_code.items() if len(w) > 1}, "one code, two names"
    fcs, plant = set(fcs_event_table().codes()), set(plant_event_table().codes())
    unrendered = [(where, code) for comp, where, code in defs if comp is not I.EXECUTIVE
                  and code not in (fcs if comp in FCS_BLOCKS else plant)]
    assert not unrendered, f"codes no table renders: {unrendered}"
    assert set(TO_TELEMETRY) <= fcs and all(code in I.EXECUTIVE for code in TO_TELEMETRY)


def test_no_module_allocates_event_codes_outside_the_block_table():
    named = {m for c in I.COMPONENTS for m in c.defined_in}
    strays = []
    for path in sorted([*ROOT.joinpath("fcs").rglob("*.py"), *ROOT.joinpath("sim_bridge").rglob("*.py")]):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        if module not in named and _top_level_ev_names(path):
            strays.append(f"{module}: {_top_level_ev_names(path)}")
    assert not strays, f"EV_* codes defined outside the modules fcs.runtime.event_ids names: {strays}"


def test_blocks_that_overlap_or_an_offset_outside_its_block_are_refused():
    I.check_blocks(I.COMPONENTS)
    with pytest.raises(ValueError, match="overlap"):
        I.check_blocks((I.EventIds("a", 100), I.EventIds("b", 150)))
    with pytest.raises(ValueError, match="starts at 0"):
        I.check_blocks((I.EventIds("a", 0),))
    with pytest.raises(ValueError, match="outside 0..99"):
        I.FCS_NODE.code(100)
    assert I.component_of(I.PLANT_LINK.code(REJECTS + R.BAD_CRC)) is I.PLANT_LINK
    assert I.component_of(99) is None


def test_a_code_registered_twice_in_a_process_table_is_refused():
    with pytest.raises(ValueError, match="already registered"):
        process_event_table(((I.FCS_LINK.code(FLOOD), "INFO", "twice"),), I.FCS_LINK, "fcs")


def test_a_task_overrun_reaches_the_recording_with_the_tasks_name():
    """The executive's overrun event carries the task's id; the node passes it on with a code of that task."""
    from fcs.app.node import FCS_TASKS, TASK_OVERRUN_EVENTS
    table = fcs_event_table()
    assert list(TASK_OVERRUN_EVENTS) == [t.name for t in FCS_TASKS]
    for name, code in TASK_OVERRUN_EVENTS.items():
        assert code in I.FCS_NODE
        assert table.render(code, 412.4) == ("fcs: " + name + " task overran its budget: 412 us", "WARN")
