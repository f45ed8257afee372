"""Command-line options declared once: a field of the options record carries its argument and its range.

A process's options are a frozen dataclass (fcs.app.options.FcsOptions, sim_bridge.app.options.PlantOptions,
the campaign command's): each field is declared with `option(default, help, ...)`, and from the fields
`add_options` builds the argparse arguments (in field order, a field's type from its annotation: int,
float, a string; bool is a flag) and `check_ranges` the range checks (StartupError naming the option).
A help text may name `{default}` (the field's) and names of the record's `CLI` context (the processes':
`{peer}`, `{rrd_name}`, `{spin_note}`) or of add_options' keywords; a subclass changes a default with
`redefault`.
"""
from __future__ import annotations

import argparse
import dataclasses
import math

_KEY = "cli"
_TYPES = {"int": int, "float": float}
_NONE = object()   # option(cli_default=...) not given: argparse's default is the record's


class StartupError(ValueError):
    """Bad command-line input found before the loop starts (the process exits 2)."""


def option(default=None, help: str = "", *, range: tuple[float, float] | None = None, range_text: str = "",
           cli_default=_NONE, flag: str = "", positional: bool = False, group: str = "", **argparse_kw):
    """A dataclass field that is a command-line option: `default` is the record's; `cli_default` what
    argparse gives when the option is absent, if that differs (None: "not given", for options resolved
    later); `range` (lo, hi) is checked after parsing (`range_text`, e.g. "at least 1", words it);
    `flag` the option's name if not --field-name; `group` an argument group's title; the rest
    (metavar, choices, nargs, const, required) goes to add_argument as is."""
    meta = {"help": help, "range": range, "range_text": range_text, "cli_default": cli_default, "flag": flag,
            "positional": positional, "group": group, "kw": argparse_kw}
    return dataclasses.field(default=default, metadata={_KEY: meta})


def redefault(cls, name: str, default):
    """`cls`'s option `name` with another default (a subclass's field: same argument, same range)."""
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    return dataclasses.field(default=default, metadata=f.metadata)


def _options(cls):
    for f in dataclasses.fields(cls):
        meta = f.metadata.get(_KEY)
        if meta is not None:
            yield f, meta


def flag_of(f, meta) -> str:
    return meta["flag"] or "--" + f.name.replace("_", "-")


def add_options(p: argparse.ArgumentParser, cls, **context: str) -> None:
    """Every option of the record `cls` as an argument of `p`, in field order; the help texts' names
    from cls.CLI and `context`."""
    context = {**getattr(cls, "CLI", {}), **context}
    groups: dict[str, argparse._ArgumentGroup] = {}
    for f, meta in _options(cls):
        kw = dict(meta["kw"])
        help_text = meta["help"]
        for key, value in (*context.items(), ("default", f"{f.default:g}" if isinstance(f.default, float)
                                              else str(f.default))):
            help_text = help_text.replace("{" + key + "}", value)
        kw["help"] = help_text
        kind = (f.type if isinstance(f.type, str) else f.type.__name__).replace(" | None", "")
        if kind == "bool":
            kw["action"] = "store_true"
        else:
            if kind in _TYPES:
                kw["type"] = _TYPES[kind]
            kw["default"] = f.default if meta["cli_default"] is _NONE else meta["cli_default"]
            if kw.get("const") == "=default":
                kw["const"] = f.default
        target = p
        if meta["group"]:
            target = groups.get(meta["group"]) or groups.setdefault(meta["group"], p.add_argument_group(meta["group"]))
        if meta["positional"]:
            target.add_argument(f.name, **kw)
        else:
            target.add_argument(flag_of(f, meta), **kw)


def check_ranges(args, cls) -> None:
    """Each option of `cls` with a range: args.<name> absent (None), or a finite number within it;
    else StartupError naming the option."""
    for f, meta in _options(cls):
        if meta["range"] is None:
            continue
        lo, hi = meta["range"]
        v = getattr(args, f.name)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            what = meta["range_text"] or f"a finite number in [{lo:g}, {hi:g}]"
            raise StartupError(f"{flag_of(f, meta)} must be {what}, got {v!r}")


def record_from(cls, args):
    """The record `cls` from parsed arguments (the fields it has)."""
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in vars(args).items() if k in names})
