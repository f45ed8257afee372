"""Files a process writes and reads, safely: atomic (temp file + rename), never through a symlink, with
stated modes, and private files read only if they are regular files owned by the user.

Modes (the README's security section): the signing key, its replay state, the .tlog files (captured
signed traffic) and the checkpoint (state a restart trusts) are PRIVATE_MODE 0600; summaries,
histories, metrics and plots are SHARED_MODE 0640 (the run folder is 0750: the user's group may
read the results, nobody else anything). The processes and `hsv run` also set the umask to 0027
(RUN_UMASK), so files written by libraries (rerun's .rrd, matplotlib's plots, the logs) get 0640 too.
"""
from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

import numpy as np

PRIVATE_MODE = 0o600
SHARED_MODE = 0o640
RUN_UMASK = 0o027
_WRITE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC


class UnsafeFileError(ValueError):
    """A file that must not be trusted or written through (symlink, FIFO, device, another owner, ...)."""


def open_for_writing(path: str | os.PathLike, mode: int = PRIVATE_MODE) -> int:
    """A file descriptor of `path`, created with `mode` or truncated: refuses a symlink (O_NOFOLLOW),
    anything but a regular file and a file of another owner (checked before truncating)."""
    p = Path(path)
    try:
        fd = os.open(p, _WRITE_FLAGS | os.O_NONBLOCK, mode)
    except OSError as exc:
        raise UnsafeFileError(f"cannot write {p}: {exc.strerror}"
                              f"{' (a symbolic link is never written through)' if exc.errno == errno.ELOOP else ''}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeFileError(f"cannot write {p}: not a regular file")
        if st.st_uid != os.geteuid():
            raise UnsafeFileError(f"cannot write {p}: owned by uid {st.st_uid}, not by this user")
        os.fchmod(fd, mode)
        os.ftruncate(fd, 0)
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def write_atomic(path: str | os.PathLike, data: bytes, mode: int = SHARED_MODE, fsync: bool = False) -> None:
    """`data` at `path` through a temp file in the same folder and a rename (readers see the old or
    the new file, never half); the temp file is opened as open_for_writing does."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    fd = open_for_writing(tmp, mode)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        if fsync:
            os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)


def read_private(path: str | os.PathLike, max_bytes: int, what: str) -> bytes:
    """The content of a private file: opened without following a symlink and without blocking (a FIFO
    cannot hang the process), then checked on the open descriptor: a regular file, owned by this user,
    not accessible by group or others, at most max_bytes. UnsafeFileError names `what` and the reason;
    FileNotFoundError if it does not exist."""
    return _read_checked(path, max_bytes, what, private=True)


def read_regular(path: str | os.PathLike, max_bytes: int, what: str) -> bytes:
    """As read_private, for a file the user's group may read (a result file: 0640): a regular file of
    this user, not a symlink, FIFO or device, at most max_bytes."""
    return _read_checked(path, max_bytes, what, private=False)


def _read_checked(path, max_bytes: int, what: str, private: bool) -> bytes:
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise
    except OSError as exc:
        why = "it is a symbolic link" if exc.errno == errno.ELOOP else exc.strerror
        raise UnsafeFileError(f"{what} {p}: cannot open it: {why}") from None
    try:
        st = os.fstat(fd)  # of the opened file, so a swap between check and read cannot fool us
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeFileError(f"{what} {p} is not a regular file ({_kind(st.st_mode)})")
        if st.st_uid != os.geteuid():
            raise UnsafeFileError(f"{what} {p} is owned by uid {st.st_uid}, not by this user (uid "
                                  f"{os.geteuid()}): someone else could read or replace it")
        if private and st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
            raise UnsafeFileError(f"{what} {p} has mode {stat.S_IMODE(st.st_mode):04o}: it must not be "
                                  f"accessible by group or others (chmod 600 {p})")
        if st.st_size > max_bytes:
            raise UnsafeFileError(f"{what} {p} is {st.st_size} bytes, more than {max_bytes}")
        chunks, left = [], max_bytes + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 24))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISDIR, "a directory"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def write_json_atomic(path: str | os.PathLike, data, mode: int = SHARED_MODE) -> None:
    """`data` as indented JSON (numpy scalars and arrays converted) at `path`, atomically."""
    text = json.dumps(data, indent=2, default=_json_default) + "\n"
    write_atomic(path, text.encode(), mode)


def save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray], mode: int = SHARED_MODE) -> None:
    """Arrays into an .npz at `path`, atomically."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    fd = open_for_writing(tmp, mode)
    with os.fdopen(fd, "wb") as fh:
        np.savez(fh, **arrays)
    os.replace(tmp, path)


def load_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)
