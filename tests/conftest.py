"""Shared fixtures: paper scenario runs are computed once per test session and reused."""
from __future__ import annotations

import functools
import os
import sys

import pytest

os.environ.setdefault("MAVLINK20", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


@functools.lru_cache(maxsize=None)
def _paper_run(name: str, estimator: str | None = None):
    from sim_bridge.tools.closed_loop import run_inprocess
    from sim_bridge.tools.scenario import load_scenario
    over = {"fcs": {"estimator": estimator}} if estimator else {}
    sc = load_scenario(name, **over)
    return sc, run_inprocess(sc)


@pytest.fixture(scope="session")
def paper_run():
    """paper_run(name, estimator=None) -> (scenario, RunResult), cached for the session."""
    return _paper_run
