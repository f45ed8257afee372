"""Sleeping to an absolute deadline, and waiting for a socket until one, through libc (ctypes).

`time.sleep` takes a relative float and wakes late by the time it took to compute it; Python's
`select.poll` rounds its timeout up to whole milliseconds. A 1 kHz loop needs neither:
  sleep_until_ns(deadline_ns)          clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME): the kernel wakes
                                       the thread at the deadline itself, however late the call was made
  wait_readable_until_ns(fd, deadline) ppoll() on one descriptor with a nanosecond timeout: returns as
                                       soon as a datagram is there, or at the deadline
Both release the GIL while they wait (ctypes.CDLL), retry on EINTR, and reuse one preallocated
timespec / pollfd (a call allocates only ctypes' small argument objects, freed at once). Under
SCHED_FIFO the kernel gives a thread no timer slack, so the wake-up is as early as the host lets it be.
Where libc or these calls are missing (not Linux), `available()` is False and the callers fall back to
time.sleep / select.

`sleep_then_spin_until_ns` is the waiting of the tickers: sleep to `deadline - spin_margin`, then spin
on the clock for at most that margin (a short one: spinning under SCHED_FIFO hits RT throttling, and
the two cores here are shared by the plant, the flight computers and the telemetry drains).
"""
from __future__ import annotations

import ctypes
import errno
import os
import select
import time

CLOCK_MONOTONIC = 1
TIMER_ABSTIME = 1
POLLIN = 0x001
_NS_PER_S = 1_000_000_000


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class _PollFd(ctypes.Structure):
    _fields_ = [("fd", ctypes.c_int), ("events", ctypes.c_short), ("revents", ctypes.c_short)]


def _load_libc():
    try:
        libc = ctypes.CDLL(None, use_errno=True)   # the process's own symbols: libc, no ldconfig subprocess
        libc.clock_nanosleep.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
        libc.clock_nanosleep.restype = ctypes.c_int
        libc.ppoll.argtypes = (ctypes.c_void_p, ctypes.c_ulong, ctypes.c_void_p, ctypes.c_void_p)
        libc.ppoll.restype = ctypes.c_int
        return libc
    except (OSError, AttributeError):
        return None


_LIBC = _load_libc() if os.name == "posix" else None
_TS = _Timespec()
_TS_P = ctypes.addressof(_TS)
_PFD = _PollFd()
_PFD_P = ctypes.addressof(_PFD)
_now = time.monotonic_ns


def available() -> bool:
    """clock_nanosleep and ppoll are there (Linux, glibc or musl)."""
    return _LIBC is not None


def sleep_until_ns(deadline_ns: int) -> None:
    """Sleep until CLOCK_MONOTONIC reaches `deadline_ns` [ns] (absolute; returns at once if past)."""
    if _LIBC is None:
        left = deadline_ns - _now()
        if left > 0:
            time.sleep(left / _NS_PER_S)
        return
    _TS.tv_sec, _TS.tv_nsec = divmod(deadline_ns, _NS_PER_S)
    nanosleep = _LIBC.clock_nanosleep
    while nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, _TS_P, None) == errno.EINTR:
        pass


def wait_readable_until_ns(fd: int, deadline_ns: int) -> bool:
    """Wait until `fd` is readable or CLOCK_MONOTONIC reaches `deadline_ns` [ns]; True if readable.
    fd < 0: just sleep to the deadline (False)."""
    if fd < 0:
        sleep_until_ns(deadline_ns)
        return False
    left = deadline_ns - _now()
    if left <= 0:
        left = 0
    if _LIBC is None:
        return bool(select.select((fd,), (), (), left / _NS_PER_S)[0])
    _PFD.fd, _PFD.events, _PFD.revents = fd, POLLIN, 0
    _TS.tv_sec, _TS.tv_nsec = divmod(left, _NS_PER_S)
    r = _LIBC.ppoll(_PFD_P, 1, _TS_P, None)
    if r < 0:               # EINTR (a signal): the caller's loop checks the clock and waits again
        return False
    return r > 0


def sleep_then_spin_until_ns(deadline_ns: int, spin_margin_ns: int, now_ns=_now, sleep_until=sleep_until_ns) -> None:
    """Wait until `now_ns() >= deadline_ns`: sleep to `deadline - spin_margin_ns`, then spin.

    `now_ns` / `sleep_until` are injectable so the logic is checked without wall time."""
    if deadline_ns - now_ns() > spin_margin_ns:
        sleep_until(deadline_ns - spin_margin_ns)
    while now_ns() < deadline_ns:
        pass
