"""Fault spec parsing: accepted grammar, per-direction overrides, errors naming the key, round trip."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_bridge.tools.faults.spec import (
    DEFAULT_HOLD_MS,
    FaultSpec,
    FaultSpecError,
    LinkFaults,
    format_fault_spec,
    parse_fault_spec,
)


def test_empty_spec_is_transparent():
    for text in ("", "   "):
        spec = parse_fault_spec(text)
        assert spec == FaultSpec()
        assert spec.is_transparent
        assert spec.seed == 0


def test_full_example_from_the_cli_doc():
    spec = parse_fault_spec("loss=0.05,dup=0.02,reorder=0.01,corrupt=0.01,delay_ms=2,outage=20:0.5")
    expected = LinkFaults(loss=0.05, dup=0.02, reorder=0.01, corrupt=0.01, delay_ms=2.0, outages=((20.0, 0.5),))
    assert spec.up == expected
    assert spec.down == expected
    assert not spec.is_transparent


def test_direction_overrides_win_regardless_of_order_and_outages_add():
    spec = parse_fault_spec("up.loss=0.1, loss=0.02, down.delay_ms=5, outage=40:1, outage=20:0.5, up.outage=30:2, seed=7")
    assert spec.up.loss == 0.1 and spec.down.loss == 0.02
    assert spec.up.delay_ms == 0.0 and spec.down.delay_ms == 5.0
    assert spec.up.outages == ((20.0, 0.5), (30.0, 2.0), (40.0, 1.0))
    assert spec.down.outages == ((20.0, 0.5), (40.0, 1.0))
    assert spec.seed == 7
    assert spec.direction("up") is spec.up and spec.direction("down") is spec.down


def test_keys_are_case_insensitive_and_jitter_and_hold_parse():
    spec = parse_fault_spec("LOSS=0.5,Jitter_ms=3,reorder_hold_ms=2.5")
    assert spec.up.loss == 0.5 and spec.up.jitter_ms == 3.0 and spec.up.reorder_hold_ms == 2.5
    assert parse_fault_spec("").up.reorder_hold_ms == DEFAULT_HOLD_MS


@pytest.mark.parametrize(
    ("text", "key", "fragment"),
    [
        ("los=0.1", "los", "unknown key"),
        ("loss=1.5", "loss", "probability"),
        ("loss=-0.1", "loss", "probability"),
        ("dup=abc", "dup", "not a number"),
        ("corrupt=nan", "corrupt", "finite"),
        ("reorder=inf", "reorder", "finite"),
        ("delay_ms=-1", "delay_ms", "in [0, 10000] ms"),
        ("delay_ms=20000", "delay_ms", "10000"),
        ("jitter_ms=-0.5", "jitter_ms", "in [0, 10000] ms"),
        ("reorder_hold_ms=0", "reorder_hold_ms", "(0,"),
        ("outage=20", "outage", "START:LENGTH"),
        ("outage=20:0", "outage", "LENGTH must be > 0"),
        ("outage=-1:2", "outage", "START must be >= 0"),
        ("up.outage=1:x", "up.outage", "not a number"),
        ("seed=1.5", "seed", "integer"),
        ("seed=-3", "seed", "2**63"),
        ("up.seed=3", "up.seed", "global"),
        ("side.loss=0.1", "side.loss", "unknown direction"),
        ("up.lose=0.1", "up.lose", "unknown key"),
        ("loss=0.1,loss=0.2", "loss", "more than once"),
        ("seed=1,seed=2", "seed", "more than once"),
        ("down.dup=0.1,down.dup=0.1", "down.dup", "more than once"),
        ("loss", "loss", "key=value"),
        ("loss=", "loss", "missing value"),
        ("loss=0.1,,dup=0.1", "item 2", "empty item"),
        ("loss=0.1,", "item 2", "empty item"),
    ],
)
def test_bad_specs_are_refused_naming_the_key(text, key, fragment):
    with pytest.raises(FaultSpecError) as info:
        parse_fault_spec(text)
    assert info.value.key == key
    assert f"'{key}'" in str(info.value)
    assert fragment in str(info.value)


def test_non_string_and_direct_construction_are_validated():
    with pytest.raises(FaultSpecError):
        parse_fault_spec(None)  # type: ignore[arg-type]
    with pytest.raises(FaultSpecError) as info:
        LinkFaults(loss=2.0)
    assert info.value.key == "loss"
    with pytest.raises(FaultSpecError):
        LinkFaults(outages=((5.0, 1.0), (1.0, 1.0)))
    with pytest.raises(FaultSpecError):
        FaultSpec(seed=-1)
    with pytest.raises(ValueError):
        FaultSpec().direction("sideways")


_prob = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)
_ms = st.floats(min_value=0.0, max_value=10_000.0, allow_nan=False)
_window = st.tuples(st.floats(min_value=0.0, max_value=1e6, allow_nan=False),
                    st.floats(min_value=1e-6, max_value=1e3, allow_nan=False))
_link = st.builds(
    LinkFaults, loss=_prob, dup=_prob, reorder=_prob, corrupt=_prob, delay_ms=_ms, jitter_ms=_ms,
    reorder_hold_ms=st.floats(min_value=1e-3, max_value=1000.0, allow_nan=False),
    outages=st.lists(_window, max_size=3).map(lambda w: tuple(sorted(w))),
)


@settings(max_examples=200, deadline=None)
@given(up=_link, down=_link, seed=st.integers(min_value=0, max_value=2**63 - 1), same=st.booleans())
def test_format_then_parse_round_trips(up, down, seed, same):
    spec = FaultSpec(up=up, down=up if same else down, seed=seed)
    assert parse_fault_spec(format_fault_spec(spec)) == spec


def test_format_of_transparent_spec_is_empty():
    assert format_fault_spec(FaultSpec()) == ""
