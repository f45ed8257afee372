"""Fault specification for the UDP fault proxy: data model, parser and canonical formatter.

Grammar (comma-separated ``key=value`` items; whitespace around items is ignored; keys are
case-insensitive; an empty string means a transparent proxy)::

    loss=P          drop probability per datagram, P in [0, 1]
    dup=P           probability a datagram is sent twice (back to back)
    reorder=P       probability a datagram is held back and sent after the next one
    corrupt=P       probability a datagram is damaged: 3/4 of the time 1-3 random bits are
                    flipped, 1/4 of the time it is truncated to a random shorter length (>= 1 byte)
    delay_ms=D      fixed added one-way delay, milliseconds, 0 <= D <= 10000
    jitter_ms=J     extra delay drawn uniformly from [0, J) ms on top of delay_ms, 0 <= J <= 10000;
                    order-preserving (a datagram is never released before an earlier one)
    reorder_hold_ms=H  longest time a reorder-held datagram waits for a successor, 0 < H <= 1000
                    (default 10); after that it is released alone (counted as reorder_timeouts)
    outage=S:L      drop everything arriving in [S, S+L) seconds after the proxy's time origin;
                    S >= 0, L > 0; may repeat (outage=20:0.5,outage=40:1)
    seed=N          integer seed, 0 <= N < 2**63 (default 0: runs are reproducible by default)

Direction prefixes: ``up.KEY`` applies to fcs->plant only, ``down.KEY`` to plant->fcs only. An
unprefixed key sets both directions; a prefixed key overrides it for its direction whatever the
order in the string. ``outage`` is additive: ``up.outage=...`` adds a window to the uplink on top
of the unprefixed (both-direction) windows. ``seed`` is global only. Repeating any key other than
``outage`` in the same scope is refused.

Example: ``loss=0.05,dup=0.02,reorder=0.01,corrupt=0.01,delay_ms=2,outage=20:0.5,down.loss=0.1``
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

PROBABILITY_KEYS = ("loss", "dup", "reorder", "corrupt")
DELAY_KEYS = ("delay_ms", "jitter_ms")
HOLD_KEY = "reorder_hold_ms"
OUTAGE_KEY = "outage"
SEED_KEY = "seed"
DIRECTIONS = ("up", "down")
KNOWN_KEYS = PROBABILITY_KEYS + DELAY_KEYS + (HOLD_KEY, OUTAGE_KEY, SEED_KEY)

MAX_DELAY_MS = 10_000.0
MAX_HOLD_MS = 1_000.0
DEFAULT_HOLD_MS = 10.0
MAX_SEED = 2**63 - 1


class FaultSpecError(ValueError):
    """Refused fault spec; ``key`` names the offending key as written (e.g. ``up.loss``)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"fault spec: '{key}': {message}")
        self.key = key


def _check_scalar(key: str, name: str, value: float) -> None:
    """Validate one per-direction scalar field; ``key`` is used in the error message."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FaultSpecError(key, f"must be a number, got {value!r}")
    if not math.isfinite(value):
        raise FaultSpecError(key, f"must be finite, got {value!r}")
    if name in PROBABILITY_KEYS:
        if not 0.0 <= value <= 1.0:
            raise FaultSpecError(key, f"must be a probability in [0, 1], got {value!r}")
    elif name in DELAY_KEYS:
        if not 0.0 <= value <= MAX_DELAY_MS:
            raise FaultSpecError(key, f"must be in [0, {MAX_DELAY_MS:g}] ms, got {value!r}")
    elif name == HOLD_KEY:
        if not 0.0 < value <= MAX_HOLD_MS:
            raise FaultSpecError(key, f"must be in (0, {MAX_HOLD_MS:g}] ms, got {value!r}")


def _check_outage(key: str, start_s: float, length_s: float) -> None:
    for value in (start_s, length_s):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise FaultSpecError(key, f"START and LENGTH must be finite numbers, got {value!r}")
    if start_s < 0.0:
        raise FaultSpecError(key, f"START must be >= 0 s, got {start_s!r}")
    if length_s <= 0.0:
        raise FaultSpecError(key, f"LENGTH must be > 0 s, got {length_s!r}")


@dataclass(frozen=True)
class LinkFaults:
    """Faults applied to one direction of the link. Probabilities per datagram; times in ms / s."""

    loss: float = 0.0
    dup: float = 0.0
    reorder: float = 0.0
    corrupt: float = 0.0
    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    reorder_hold_ms: float = DEFAULT_HOLD_MS
    outages: tuple[tuple[float, float], ...] = ()  # (start_s, length_s), sorted by start

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name != "outages":
                _check_scalar(f.name, f.name, getattr(self, f.name))
        if not isinstance(self.outages, tuple):
            raise FaultSpecError(OUTAGE_KEY, "outages must be a tuple of (start_s, length_s)")
        for window in self.outages:
            if not isinstance(window, tuple) or len(window) != 2:
                raise FaultSpecError(OUTAGE_KEY, f"window must be (start_s, length_s), got {window!r}")
            _check_outage(OUTAGE_KEY, window[0], window[1])
        if list(self.outages) != sorted(self.outages):
            raise FaultSpecError(OUTAGE_KEY, "outage windows must be sorted by start")

    @property
    def is_transparent(self) -> bool:
        """True when this direction forwards every datagram unchanged and without added delay."""
        return (
            self.loss == 0.0 and self.dup == 0.0 and self.reorder == 0.0 and self.corrupt == 0.0
            and self.delay_ms == 0.0 and self.jitter_ms == 0.0 and not self.outages
        )


@dataclass(frozen=True)
class FaultSpec:
    """Both directions' faults plus the seed. ``up`` = fcs->plant, ``down`` = plant->fcs."""

    up: LinkFaults = field(default_factory=LinkFaults)
    down: LinkFaults = field(default_factory=LinkFaults)
    seed: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise FaultSpecError(SEED_KEY, f"must be an integer in [0, 2**63), got {self.seed!r}")
        for name in DIRECTIONS:
            if not isinstance(getattr(self, name), LinkFaults):
                raise FaultSpecError(name, "must be a LinkFaults")

    @property
    def is_transparent(self) -> bool:
        """True when neither direction injects any fault."""
        return self.up.is_transparent and self.down.is_transparent

    def direction(self, name: str) -> LinkFaults:
        """Faults of direction ``"up"`` or ``"down"``."""
        if name not in DIRECTIONS:
            raise ValueError(f"direction must be 'up' or 'down', got {name!r}")
        return self.up if name == "up" else self.down


def _parse_float(key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FaultSpecError(key, f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise FaultSpecError(key, f"must be finite, got {text!r}")
    return value


def _parse_outage(key: str, text: str) -> tuple[float, float]:
    parts = text.split(":")
    if len(parts) != 2:
        raise FaultSpecError(key, f"expected START:LENGTH in seconds, got {text!r}")
    start_s = _parse_float(key, parts[0].strip())
    length_s = _parse_float(key, parts[1].strip())
    _check_outage(key, start_s, length_s)
    return (start_s, length_s)


def _parse_seed(key: str, text: str) -> int:
    try:
        seed = int(text, 10)
    except ValueError:
        raise FaultSpecError(key, f"must be an integer, got {text!r}") from None
    if not 0 <= seed <= MAX_SEED:
        raise FaultSpecError(key, f"must be in [0, 2**63), got {text!r}")
    return seed


def _split_key(raw_key: str) -> tuple[str | None, str]:
    """Split ``up.loss`` into ``("up", "loss")``; unprefixed keys give ``(None, key)``."""
    scope, dot, name = raw_key.partition(".")
    if not dot:
        scope, name = None, raw_key
    elif scope not in DIRECTIONS:
        raise FaultSpecError(raw_key, f"unknown direction {scope!r} (use 'up' = fcs->plant or 'down' = plant->fcs)")
    if name not in KNOWN_KEYS:
        raise FaultSpecError(raw_key, f"unknown key (known: {', '.join(KNOWN_KEYS)})")
    if name == SEED_KEY and scope is not None:
        raise FaultSpecError(raw_key, "seed is global, not per direction")
    return scope, name


def parse_fault_spec(text: str) -> FaultSpec:
    """Parse a fault spec string (grammar in the module docstring); raise FaultSpecError on bad input."""
    if not isinstance(text, str):
        raise FaultSpecError("spec", f"must be a string, got {type(text).__name__}")
    scalars: dict[str | None, dict[str, float]] = {None: {}, "up": {}, "down": {}}
    outages: dict[str | None, list[tuple[float, float]]] = {None: [], "up": [], "down": []}
    seed = 0
    seed_seen = False
    stripped = text.strip()
    items = stripped.split(",") if stripped else []
    for index, item in enumerate(items):
        raw_key, eq, raw_value = item.partition("=")
        raw_key = raw_key.strip().lower()
        raw_value = raw_value.strip()
        if not raw_key and not raw_value:
            raise FaultSpecError(f"item {index + 1}", "empty item (stray comma?)")
        if not eq:
            raise FaultSpecError(raw_key, "expected key=value")
        if not raw_value:
            raise FaultSpecError(raw_key, "missing value")
        scope, name = _split_key(raw_key)
        if name == OUTAGE_KEY:
            outages[scope].append(_parse_outage(raw_key, raw_value))
        elif name == SEED_KEY:
            if seed_seen:
                raise FaultSpecError(raw_key, "given more than once")
            seed, seed_seen = _parse_seed(raw_key, raw_value), True
        else:
            if name in scalars[scope]:
                raise FaultSpecError(raw_key, "given more than once")
            value = _parse_float(raw_key, raw_value)
            _check_scalar(raw_key, name, value)
            scalars[scope][name] = value
    built = {}
    for direction in DIRECTIONS:
        merged = {**scalars[None], **scalars[direction]}
        windows = tuple(sorted(outages[None] + outages[direction]))
        built[direction] = LinkFaults(outages=windows, **merged)
    return FaultSpec(up=built["up"], down=built["down"], seed=seed)


def _format_number(value: float) -> str:
    """Shortest text that parses back to exactly ``value``."""
    return repr(float(value))


def format_fault_spec(spec: FaultSpec) -> str:
    """Canonical text of ``spec``; ``parse_fault_spec(format_fault_spec(s)) == s`` for every spec."""
    defaults = LinkFaults()
    items: list[str] = []
    for f in fields(LinkFaults):
        if f.name == "outages":
            continue
        up_value, down_value = getattr(spec.up, f.name), getattr(spec.down, f.name)
        if up_value == down_value:
            if up_value != getattr(defaults, f.name):
                items.append(f"{f.name}={_format_number(up_value)}")
            continue
        items.append(f"up.{f.name}={_format_number(up_value)}")
        items.append(f"down.{f.name}={_format_number(down_value)}")
    if spec.up.outages == spec.down.outages:
        scoped = [(None, spec.up.outages)]
    else:
        scoped = [("up", spec.up.outages), ("down", spec.down.outages)]
    for direction, windows in scoped:
        prefix = f"{direction}." if direction else ""
        for start_s, length_s in windows:
            items.append(f"{prefix}outage={_format_number(start_s)}:{_format_number(length_s)}")
    if spec.seed != 0:
        items.append(f"seed={spec.seed}")
    return ",".join(items)
