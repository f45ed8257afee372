"""The 32-byte MAVLink 2 signing key, kept in a file readable by its owner only.

A key is never accepted on a command line (it would show in `ps` and shell history): both
processes are given the *path* of the same key file. The file holds exactly 32 raw bytes.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

KEY_LEN_BYTES = 32


class KeyFileError(ValueError):
    """The key file is missing, has the wrong size or is readable by others (message says which)."""


def generate_key_file(path: str | os.PathLike, overwrite: bool = False) -> Path:
    """Write 32 random bytes (os.urandom) to `path` with mode 0600; refuse to overwrite unless asked."""
    p = Path(path)
    flags = os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if overwrite else os.O_EXCL)
    try:
        fd = os.open(p, flags, 0o600)
    except FileExistsError:
        raise KeyFileError(f"signing key file {p} already exists; refusing to overwrite it "
                           f"(pass overwrite=True to replace the key)") from None
    try:
        os.fchmod(fd, 0o600)  # O_CREAT honours the umask, and an existing file keeps its mode
        data = os.urandom(KEY_LEN_BYTES)
        if os.write(fd, data) != KEY_LEN_BYTES:
            raise KeyFileError(f"short write to signing key file {p}")
        os.fsync(fd)
    finally:
        os.close(fd)
    return p


def load_key_file(path: str | os.PathLike) -> bytes:
    """The 32-byte key in `path`; refuses a file group/world accessible or not exactly 32 bytes."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY)
    except FileNotFoundError:
        raise KeyFileError(f"signing key file {p} does not exist (create one with "
                           f"`hsv keygen {p}`)") from None
    except OSError as exc:
        raise KeyFileError(f"cannot open signing key file {p}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)  # of the opened file, so a swap between check and read cannot fool us
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"signing key file {p} is not a regular file")
        if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
            raise KeyFileError(f"signing key file {p} has mode {stat.S_IMODE(st.st_mode):04o}: it "
                               f"must not be accessible by group or others (chmod 600 {p})")
        if st.st_size != KEY_LEN_BYTES:
            raise KeyFileError(f"signing key file {p} is {st.st_size} bytes; a MAVLink 2 signing "
                               f"key is exactly {KEY_LEN_BYTES} bytes")
        data = os.read(fd, KEY_LEN_BYTES + 1)
    finally:
        os.close(fd)
    if len(data) != KEY_LEN_BYTES:
        raise KeyFileError(f"signing key file {p}: read {len(data)} bytes, expected {KEY_LEN_BYTES}")
    return data
