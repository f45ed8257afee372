"""Copies between a compiled flight computer's buffer and its reference twin, by the layout's names.

The reference objects are the canonical form of the state: checkpoints, the cross-channel state, safe
mode and warm restarts run on them (`Twin.call`; the UKF's filterpy x and P live there too), so a checkpoint
written by one kernel mode restores in the other and those rare paths behave as the reference by
construction; the 1 kHz cycle runs on the buffer. `Twin` binds a reference FlightComputer and a buffer:
`pull()` copies the buffer into the objects (before a reference call), `push()` the objects into the
buffer (after it); `groups` restricts a copy to part of the state.
"""
from __future__ import annotations

import operator

import numpy as np

from fcs.law.kernels.layout import ENTRIES, OFF

_NONE = -1.0   # an int-or-None field's None


def groups_of(ref) -> frozenset:
    """The layout groups a reference flight computer has (layout.ENTRIES)."""
    g = {"fc", "dsc", "est"}
    if ref.limiter is not None:
        g.add("limiter")
    if ref._limit_aware:
        g.add("limit")
    if ref.estimator.name.startswith("smo"):
        g.add("smo")
    if ref.estimator.name == "ukf":
        g.update(("ukf", "ukf1k"))
    return frozenset(g)


def _path(name: str) -> tuple[str, str]:
    parent, _, attr = name.rpartition(".")
    return parent, attr


class Twin:
    """A reference flight computer `ref` and the buffer `b` of its compiled twin (banks: params.build_buffer)."""

    def __init__(self, ref, b: np.ndarray, banks: dict) -> None:
        self.ref, self.b = ref, b
        self.groups = groups_of(ref)
        self._entries = []           # (group, owner path, attr, kind, offset, size)
        for name, size, kind, *grp in ENTRIES:
            if kind in ("p", "k") or grp[0] not in self.groups:
                continue
            parent, attr = _path(name)
            self._entries.append((grp[0], parent, attr, kind, OFF[name], size))
        self._selected: dict = {}
        self._arrays = []            # (group, array getter, offset, size)
        for bank, offs in banks.items():
            grp = "dsc" if bank.startswith("dsc") else "smo"
            for arr, at in offs.items():
                get = operator.attrgetter(f"{bank}.{arr}")
                self._arrays.append((grp, get, at, get(ref).size))
        self._end = max(at + size for *_, at, size in self._entries) if self._entries else 0

    def _select(self, groups):
        """(owners, arrays) of `groups` (None: all), computed once per set of groups: the entries by owner
        object (its path), so that each copy resolves an owner once."""
        sel = self._selected.get(groups)
        if sel is None:
            by_owner: dict = {}
            for grp, parent, attr, kind, at, size in self._entries:
                if groups is None or grp in groups:
                    by_owner.setdefault(parent, []).append((attr, kind, at, size))
            owners = [((operator.attrgetter(p) if p else (lambda r: r)), tuple(es)) for p, es in by_owner.items()]
            sel = self._selected[groups] = (owners, [a for a in self._arrays if groups is None or a[0] in groups])
        return sel

    def push(self, groups=None) -> None:
        """The reference objects' state into the buffer (one slice store for the scalars)."""
        r, b, end = self.ref, self.b, self._end
        owners, arrays = self._select(groups)
        vals = b[:end].tolist()
        for get, entries in owners:
            o = get(r)
            for attr, kind, at, size in entries:
                v = getattr(o, attr)
                if size == 1:
                    vals[at] = _NONE if v is None else float(v)
                else:
                    vals[at:at + size] = [float(e) for e in v]
        b[:end] = vals
        for grp, get, at, size in arrays:
            b[at:at + size] = get(r)

    def pull(self, groups=None) -> None:
        """The buffer into the reference objects (lists and arrays in place: others hold them)."""
        r, b = self.ref, self.b
        owners, arrays = self._select(groups)
        vals = b[:self._end].tolist()
        for get, entries in owners:
            o = get(r)
            for attr, kind, at, size in entries:
                if kind == "f":
                    setattr(o, attr, vals[at])
                elif kind == "i":
                    setattr(o, attr, int(vals[at]))
                elif kind == "b":
                    setattr(o, attr, vals[at] != 0.0)
                elif kind == "n":
                    setattr(o, attr, None if vals[at] == _NONE else int(vals[at]))
                elif kind == "T":
                    setattr(o, attr, tuple(vals[at:at + size]))
                elif kind == "L":
                    getattr(o, attr)[:] = vals[at:at + size]
                elif kind == "I":
                    getattr(o, attr)[:] = [int(v) for v in vals[at:at + size]]
                else:
                    raise ValueError(f"layout kind {kind!r}")
        for grp, get, at, size in arrays:
            np.copyto(get(r), b[at:at + size])

    def call(self, fn, groups=None):
        """fn(ref) on the reference objects with the buffer's state, then their state back into the buffer."""
        self.pull(groups)
        try:
            return fn(self.ref)
        finally:
            self.push(groups)
