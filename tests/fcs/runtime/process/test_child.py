"""The one child-process wrapper (fcs.runtime.process.child.ChildProcess), with real child processes: a
child that becomes ready, one that dies before it is ready, one that ignores SIGTERM, exit codes, the
log. Every wait is on an event (the ready file, the child's exit) with a generous bound; a few seconds."""
from __future__ import annotations

import signal
import sys
import time

import pytest

from fcs.runtime.process.child import ChildProcess

pytestmark = pytest.mark.process

# A child that writes its ready file atomically (temp file + rename) and then waits for SIGTERM.
READY_CHILD = """
import json, os, signal, sys, time
out = sys.argv[1]
signal.signal(signal.SIGTERM, lambda *_: (print("got SIGTERM", flush=True), sys.exit(0)))
with open(out + ".tmp", "w") as f:
    json.dump({"pid": os.getpid(), "port": 4242}, f)
os.replace(out + ".tmp", out)
while True:
    time.sleep(0.05)
"""
IGNORES_SIGTERM = """
import signal, sys, time
signal.signal(signal.SIGTERM, signal.SIG_IGN)
open(sys.argv[1], "w").write("{}")
while True:
    time.sleep(0.05)
"""


def _python(code: str, *args: str) -> list[str]:
    return [sys.executable, "-c", code, *args]


def test_a_ready_child_is_found_ready_and_stops_cleanly_on_sigterm(tmp_path):
    ready_path = tmp_path / "child.ready"
    child = ChildProcess("ready", _python(READY_CHILD, str(ready_path)), tmp_path / "child.log")
    ready = child.wait_ready_file(ready_path, timeout_s=60.0, accept=lambda r: r.get("pid") == child.pid)
    assert ready == {"pid": child.pid, "port": 4242} and child.poll() is None and child.returncode is None
    assert child.stop(term_timeout_s=30.0) == 0 and child.returncode == 0 and not child.killed
    assert "got SIGTERM" in (tmp_path / "child.log").read_text()


def test_a_child_that_dies_before_ready_is_seen_at_once_with_its_exit_code(tmp_path):
    child = ChildProcess("dies", _python("import sys; print('bad input', file=sys.stderr); sys.exit(2)"),
                         tmp_path / "dies.log")
    t0 = time.monotonic()
    assert child.wait_ready_file(tmp_path / "never.ready", timeout_s=120.0) is None
    assert time.monotonic() - t0 < 60.0   # on its exit, not on the 120 s bound
    assert child.returncode == 2 and child.poll() == 2 and child.stop() == 2 and not child.killed
    assert "bad input" in (tmp_path / "dies.log").read_text()  # stderr in the log too


def test_a_ready_file_that_the_check_refuses_is_not_ready_and_the_bound_holds(tmp_path):
    ready_path = tmp_path / "stale.ready"
    ready_path.write_text('{"pid": 1}')   # a stale file of another process
    child = ChildProcess("sleeper", _python("import time; time.sleep(600)"))
    try:
        assert child.wait_ready_file(ready_path, timeout_s=0.3, accept=lambda r: r.get("pid") == child.pid) is None
        assert child.poll() is None       # timed out: it still runs
        assert child.wait_ready_file(ready_path, timeout_s=60.0, stop=lambda: True) is None  # stop() wins
    finally:
        assert child.stop(term_timeout_s=30.0) == -signal.SIGTERM and not child.killed


def test_a_child_that_ignores_sigterm_is_killed_after_the_bound(tmp_path):
    started = tmp_path / "started"
    child = ChildProcess("stubborn", _python(IGNORES_SIGTERM, str(started)))
    assert child.wait_ready_file(started, timeout_s=60.0) == {}   # its SIGTERM handler is in place
    assert child.stop(term_timeout_s=0.5) == -signal.SIGKILL
    assert child.killed and child.returncode == -signal.SIGKILL


def test_exit_codes_and_the_environment(tmp_path):
    code = "import os, sys; sys.exit(int(os.environ['HSV_TEST_CODE']) + (os.environ['PYTHONUNBUFFERED'] == '1'))"
    child = ChildProcess("env", _python(code), extra_env={"HSV_TEST_CODE": "6"})
    assert child.wait(60.0) == 7 and child.returncode == 7
    only = ChildProcess("only", _python("import os, sys; sys.exit(3 if 'HOME' in os.environ else 4)"),
                        env={"PATH": "/usr/bin:/bin"})
    assert only.wait(60.0) == 4   # `env` is the whole environment
    with pytest.raises(OSError):
        ChildProcess("missing", [str(tmp_path / "no-such-program")])
