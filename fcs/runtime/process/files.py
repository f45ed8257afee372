"""Files a process writes and reads, safely: atomic (temp file + rename), never through a symlink, with
stated modes, and private files read only if they are regular files owned by the user. The one place
that writes a file by temp file and rename (tests/test_one_file_writer.py keeps it so; tests/fcs/runtime/process/test_files.py): write_atomic
(bytes or text), write_json_atomic, save_npz, atomic_file (a file object for a library's writer),
atomic_path (a name for a tool's writer), create_new (never replaces), check_folder (a folder that is
safely ours).

Modes (the README's security section): the signing key, its replay state, the .tlog files (captured
signed traffic) and the checkpoint (state a restart trusts) are PRIVATE_MODE 0600; summaries,
histories, metrics and plots are SHARED_MODE 0640 (the run folder is 0750: the user's group may
read the results, nobody else anything). The processes and `hsv run` also set the umask to 0027
(RUN_UMASK), so files written by libraries (rerun's .rrd, matplotlib's plots, the logs) get 0640 too.
"""
from __future__ import annotations

import contextlib
import errno
import itertools
import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np

PRIVATE_MODE = 0o600
SHARED_MODE = 0o640
RUN_UMASK = 0o027
_WRITE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
_TEMP_SERIAL = itertools.count()  # temp names unique per call within a process (threads included)


class UnsafeFileError(ValueError):
    """A file that must not be trusted or written through (symlink, FIFO, device, another owner, ...)."""


def _owner_problem(st: os.stat_result) -> str | None:
    """Why a file or folder of stat `st` is not this user's to trust, or None."""
    if st.st_uid != os.geteuid():
        return f"owned by uid {st.st_uid}, not by this user (uid {os.geteuid()})"
    return None


def open_for_writing(path: str | os.PathLike, mode: int = PRIVATE_MODE) -> int:
    """A file descriptor of `path`, created with `mode` or truncated: refuses a symlink (O_NOFOLLOW),
    anything but a regular file and a file of another owner (checked before truncating)."""
    return _open_checked(Path(path), mode, wrap_os_errors=True)


def _open_checked(p: Path, mode: int, wrap_os_errors: bool) -> int:
    """open_for_writing; with wrap_os_errors False an OSError that is not a refused symlink (a
    missing or read-only folder, no permission) is raised as it is, as open() would."""
    try:
        fd = os.open(p, _WRITE_FLAGS | os.O_NONBLOCK, mode)
    except OSError as exc:
        if not wrap_os_errors and exc.errno != errno.ELOOP:
            raise
        raise UnsafeFileError(f"cannot write {p}: {exc.strerror}"
                              f"{' (a symbolic link is never written through)' if exc.errno == errno.ELOOP else ''}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeFileError(f"cannot write {p}: not a regular file")
        if (why := _owner_problem(st)) is not None:
            raise UnsafeFileError(f"cannot write {p}: {why}")
        os.fchmod(fd, mode)
        os.ftruncate(fd, 0)
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def _temp_beside(path: Path, suffix: str = "") -> Path:
    """A hidden temp name in `path`'s folder (same filesystem, so the rename is atomic), unique per
    process and call: .<name>.<pid>-<n>.tmp<suffix>."""
    return path.with_name(f".{path.name}.{os.getpid()}-{next(_TEMP_SERIAL)}.tmp{suffix}")


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, mode: int = SHARED_MODE, fsync: bool = False) -> Iterator[BinaryIO]:
    """A binary file object for a writer that wants one (np.savez, pyarrow, json): it writes a temp
    file beside `path`, opened as open_for_writing does; on a clean exit the file is flushed (fsynced
    if `fsync`) and renamed to `path`, so readers see the old or the new file, never half. On an
    exception the temp file is removed and `path` is untouched. A missing or unwritable folder raises
    its OSError (as open() does); what must not be written through raises UnsafeFileError."""
    path = Path(path)
    tmp = _temp_beside(path)
    fd = _open_checked(tmp, mode, wrap_os_errors=False)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, mode: int = SHARED_MODE, fsync: bool = False) -> Iterator[Path]:
    """A temp path beside `path` (same suffix) for a writer that wants a name (rerun's CLI, a code
    generator); on a clean exit the file written there is checked on its open descriptor (a regular
    file of this user, not a link), given `mode`, fsynced if asked and renamed to `path`. On an
    exception, or if the file fails the check, it is removed and `path` is untouched."""
    path = Path(path)
    tmp = _temp_beside(path, path.suffix)
    try:
        yield tmp
        try:
            fd = os.open(tmp, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
        except OSError as exc:
            raise UnsafeFileError(f"cannot publish {path}: its temp file {tmp.name}: {exc.strerror}") from None
        try:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode):
                raise UnsafeFileError(f"cannot publish {path}: its temp file is {_kind(st.st_mode)}")
            if (why := _owner_problem(st)) is not None:
                raise UnsafeFileError(f"cannot publish {path}: its temp file is {why}")
            os.fchmod(fd, mode)
            if fsync:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_atomic(path: str | os.PathLike, data: bytes | str, mode: int = SHARED_MODE,
                 fsync: bool = False) -> None:
    """`data` (bytes, or text written as UTF-8) at `path` through atomic_file."""
    with atomic_file(path, mode, fsync) as fh:
        fh.write(data.encode("utf-8") if isinstance(data, str) else data)


def create_new(path: str | os.PathLike, data: bytes, mode: int = PRIVATE_MODE, fsync: bool = False) -> None:
    """`data` in a new file at `path` with exactly `mode`: FileExistsError if the name exists (a file,
    a link, anything), so nothing is ever replaced or written through. Other OSErrors as raised."""
    fd = os.open(path, _WRITE_FLAGS | os.O_EXCL, mode)
    try:
        os.fchmod(fd, mode)  # O_CREAT honours the umask; make the mode exact
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        if fsync:
            os.fsync(fd)
    finally:
        os.close(fd)


def check_folder(path: str | os.PathLike, what: str) -> bool:
    """False if `path` does not exist; True if it is a folder safe to hold this user's files: not a
    symbolic link, a directory, owned by this user, not writable by group or others (nobody else can
    plant or swap a file in it). UnsafeFileError naming `what` otherwise."""
    p = Path(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        return False
    except OSError as exc:
        raise UnsafeFileError(f"{what}: {exc.strerror}") from None
    if stat.S_ISLNK(st.st_mode):
        raise UnsafeFileError(f"{what} is a symbolic link; give the folder itself (a folder of this user's "
                              f"files is never reached through a link)")
    if not stat.S_ISDIR(st.st_mode):
        raise UnsafeFileError(f"{what} exists and is not a folder")
    if (why := _owner_problem(st)) is not None:
        raise UnsafeFileError(f"{what} is {why}: its owner could read or plant files in it")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise UnsafeFileError(f"{what} is writable by group or others (mode {stat.S_IMODE(st.st_mode):04o}): "
                              f"they could plant files in it")
    return True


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
        if (why := _owner_problem(st)) is not None:
            raise UnsafeFileError(f"{what} {p} is {why}: someone else could read or replace it")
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


def write_json_atomic(path: str | os.PathLike, data, mode: int = SHARED_MODE, sort_keys: bool = False) -> None:
    """`data` as indented JSON (numpy scalars and arrays converted) at `path`, atomically."""
    write_atomic(path, json.dumps(data, indent=2, sort_keys=sort_keys, default=_json_default) + "\n", mode)


def save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray], mode: int = SHARED_MODE) -> None:
    """Arrays into an .npz at `path`, atomically."""
    with atomic_file(path, mode) as fh:
        np.savez(fh, **arrays)


def load_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)
