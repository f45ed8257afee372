"""Scenario and run files are written by tomli-w and read back by tomllib exactly (issue 22: the old
hand-written writer produced invalid TOML for a description with a newline and never quoted a key)."""
from __future__ import annotations

import tomllib

from sim_bridge.tools.campaign.derive import _roundtrip
from sim_bridge.tools.scenario import scenario_data, write_resolved_scenario


def test_a_resolved_scenario_with_a_multi_line_description_reads_back_exactly(tmp_path):
    description = 'Line one: "quoted"\nline two \\ with a backslash\ttab'
    out = write_resolved_scenario("fig2", tmp_path / "scenario.toml", description=description)
    back = tomllib.loads(out.read_text(encoding="utf-8"))
    _, expected = scenario_data("fig2", description=description)
    assert back == expected and back["description"] == description


def test_keys_that_need_quoting_and_nested_tables_round_trip():
    d = {"name": "x", "a key with spaces": 1, "dotted.key": 2.5, "ünïcode": [1, 2, 3],
         "fcs": {"gains": {"k-1": 0.1, "": True}}, "empty": {}}
    back, text = _roundtrip(d)
    assert back == d and '"a key with spaces"' in text and '"dotted.key"' in text
