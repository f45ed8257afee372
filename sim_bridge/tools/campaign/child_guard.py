"""`python -m sim_bridge.tools.campaign.child_guard PARENT_PID -- ARGV...`: exec ARGV so that it gets SIGTERM
when its parent dies (Linux PR_SET_PDEATHSIG, kept across exec). Set here, in the child, rather than
with subprocess's preexec_fn, which is not safe in a multi-threaded process such as a Dask worker.
If the parent is already gone (it died before the flag was set), exit 1 at once.
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] != "--":
        print("usage: python -m sim_bridge.tools.campaign.child_guard PARENT_PID -- ARGV...", file=sys.stderr)
        return 2
    parent = int(argv[0])
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        except OSError:
            pass
    if os.getppid() != parent:
        return 1
    os.execv(argv[2], argv[2:])
    return 1  # not reached


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
