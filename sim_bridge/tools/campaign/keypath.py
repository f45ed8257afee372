"""Dotted key paths into a scenario's TOML tables: `plant.drho`, `fcs.guidance.law`,
`commands.altitude_steps[0][1]` (the size of the first altitude step).

A path is a sequence of table keys (strings) and list indices (integers). Setting a value creates
missing tables on the way (so a dispersion of `fcs.guidance.law` works on a base scenario that has no
[fcs.guidance] table: the scenario loader then decides whether the key exists), but never creates a
list element. Whether the value makes sense is the scenario loader's business, not this module's.
"""
from __future__ import annotations

import re

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_\-]*)((?:\[\d+\])*)$")
_INDEX = re.compile(r"\[(\d+)\]")


class KeyPathError(ValueError):
    """A key path that cannot be parsed or followed; the message names the path."""


def parse_key(path: str) -> tuple:
    """'commands.altitude_steps[0][1]' -> ('commands', 'altitude_steps', 0, 1)."""
    if not isinstance(path, str) or not path:
        raise KeyPathError(f"a key path must be a non-empty string, got {path!r}")
    out: list = []
    for seg in path.split("."):
        m = _SEGMENT.match(seg)
        if not m:
            raise KeyPathError(f"key path {path!r}: cannot parse segment {seg!r} "
                               "(expected name or name[index], e.g. commands.altitude_steps[0][1])")
        out.append(m.group(1))
        out.extend(int(i) for i in _INDEX.findall(m.group(2)))
    return tuple(out)


def format_key(parts: tuple) -> str:
    s = ""
    for p in parts:
        s += f"[{p}]" if isinstance(p, int) else (f".{p}" if s else p)
    return s


_MISSING = object()


def get_value(d: dict, parts: tuple, default=_MISSING):
    """The value at `parts` in nested dicts/lists; `default` (or KeyPathError) if absent."""
    cur = d
    for i, p in enumerate(parts):
        if isinstance(p, int):
            if not isinstance(cur, list) or p >= len(cur):
                if default is not _MISSING:
                    return default
                raise KeyPathError(f"{format_key(parts)}: {format_key(parts[:i]) or 'the scenario'} has no "
                                   f"element [{p}]")
            cur = cur[p]
        else:
            if not isinstance(cur, dict) or p not in cur:
                if default is not _MISSING:
                    return default
                raise KeyPathError(f"{format_key(parts)}: the base scenario has no value at "
                                   f"{format_key(parts[:i + 1])}")
            cur = cur[p]
    return cur


def set_value(d: dict, parts: tuple, value) -> None:
    """Set the value at `parts`, creating missing tables (never list elements)."""
    cur = d
    for i, p in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(p, int):
            if not isinstance(cur, list) or p >= len(cur):
                raise KeyPathError(f"{format_key(parts)}: {format_key(parts[:i]) or 'the scenario'} has no "
                                   f"element [{p}]")
            cur = cur[p]
            continue
        if not isinstance(cur, dict):
            raise KeyPathError(f"{format_key(parts)}: {format_key(parts[:i])} is not a table")
        if p not in cur:
            if isinstance(nxt, int):
                raise KeyPathError(f"{format_key(parts)}: the base scenario has no list at "
                                   f"{format_key(parts[:i + 1])}")
            cur[p] = {}
        cur = cur[p]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(cur, list) or last >= len(cur):
            raise KeyPathError(f"{format_key(parts)}: {format_key(parts[:-1])} has no element [{last}]")
        cur[last] = value
    else:
        if not isinstance(cur, dict):
            raise KeyPathError(f"{format_key(parts)}: {format_key(parts[:-1])} is not a table")
        cur[last] = value
