"""Shared fixtures and guards of the suite.

- tests/support/ (hostile frames, the `hsv` harness, reference formulas) is importable by module name.
- Paper scenario runs are computed once per test session and reused (`paper_run`).
- A test that starts a process must be marked `process` (or be in a file marked so): unmarked tests
  that try to are failed with a clear message, so `make test-fast` (-m "not process and not slow")
  never starts a process and the marks stay honest.
"""
from __future__ import annotations

import functools
import os
import subprocess
import sys

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SUPPORT = os.path.join(ROOT, "tests", "support")
for p in (ROOT, SUPPORT):
    if p not in sys.path:
        sys.path.insert(0, p)


def _paper_run(name: str, estimator: str | None = None, kernels: str | None = None):
    return _paper_run_cached(name, estimator, kernels or "compiled")   # the built-ins' default: compiled


@functools.lru_cache(maxsize=None)
def _paper_run_cached(name: str, estimator: str | None, kernels: str):
    from kernel_modes import with_kernels
    from sim_bridge.tools.inprocess_loop import run_inprocess
    sc = with_kernels(name, kernels, fcs={"estimator": estimator} if estimator else None)
    return sc, run_inprocess(sc)


@pytest.fixture(scope="session")
def paper_run():
    """paper_run(name, estimator=None, kernels=None) -> (scenario, RunResult), cached for the session
    (kernels None: the scenario's own, compiled by default)."""
    return _paper_run


@pytest.fixture(autouse=True)
def _processes_need_the_mark(request, monkeypatch):
    if request.node.get_closest_marker("process") is not None:
        return
    real_init = subprocess.Popen.__init__

    def refuse(self, *args, **kwargs):
        raise AssertionError(f"{request.node.nodeid} starts a process: mark it @pytest.mark.process")

    monkeypatch.setattr(subprocess.Popen, "__init__", refuse)
    del real_init
