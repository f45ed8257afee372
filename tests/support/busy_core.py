"""One core kept busy by another process for the length of a block (what `make test-under-load` does)."""
from __future__ import annotations

import contextlib
import subprocess
import sys
from typing import Iterator


@contextlib.contextmanager
def busy_core() -> Iterator[subprocess.Popen]:
    """A `while True: pass` process (SCHED_OTHER, nice 0) during the block; killed and reaped after it."""
    p = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        yield p
    finally:
        p.kill()
        p.wait(timeout=10)
