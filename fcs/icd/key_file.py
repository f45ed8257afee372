"""The 32-byte MAVLink 2 signing key, kept in a file only its owner can read.

A key is never accepted on a command line (it would show in `ps` and shell history): both
processes are given the *path* of the same key file. The file holds exactly 32 raw bytes.

Writing: a new file only, O_CREAT|O_EXCL|O_NOFOLLOW with mode 0600, so an existing file (planted by
someone else, or a symlink to another file) is never truncated or written through; replacing a key
(`overwrite=True`, `hsv keygen --force`) writes a new file beside it and renames it over the old name
(the old inode, whoever owns it, is not touched). Loading: opened without following a symlink and
without blocking (a FIFO cannot hang the process), then checked on the open descriptor: a regular
file, owned by the user, not accessible by group or others, exactly 32 bytes.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

from fcs.runtime.process.files import PRIVATE_MODE, UnsafeFileError, create_new, read_private, write_atomic

KEY_LEN_BYTES = 32


class KeyFileError(ValueError):
    """The key file is missing, unsafe (not a regular file of the user's, readable by others) or has
    the wrong size; the message says which."""


def write_key_file(path: str | os.PathLike, data: bytes, overwrite: bool = False) -> Path:
    """`data` (32 bytes) as a new key file at `path`, mode 0600 (see the module docstring)."""
    p = Path(path)
    if len(data) != KEY_LEN_BYTES:
        raise KeyFileError(f"a MAVLink 2 signing key is exactly {KEY_LEN_BYTES} bytes")
    if not overwrite:
        try:
            create_new(p, data, PRIVATE_MODE, fsync=True)
        except FileExistsError:
            raise KeyFileError(f"signing key file {p} already exists (or is a link); refusing to overwrite "
                               f"it (hsv keygen --force replaces it with a new file)") from None
        except OSError as exc:
            raise KeyFileError(f"cannot create signing key file {p}: {exc.strerror}") from None
        return p
    try:
        write_atomic(p, data, PRIVATE_MODE, fsync=True)  # replaces the name, never writes into what it pointed to
    except UnsafeFileError as exc:
        raise KeyFileError(f"cannot replace signing key file {p}: {exc}") from None
    except OSError as exc:
        raise KeyFileError(f"cannot replace signing key file {p}: {exc.strerror}") from None
    return p


def generate_key_file(path: str | os.PathLike, overwrite: bool = False) -> Path:
    """32 random bytes (os.urandom) in a new key file at `path`, mode 0600; refuses an existing path
    unless `overwrite` (then a new file replaces the name atomically)."""
    return write_key_file(path, os.urandom(KEY_LEN_BYTES), overwrite)


def load_key_file(path: str | os.PathLike) -> bytes:
    """The 32-byte key in `path`; KeyFileError if missing, unsafe or not exactly 32 bytes."""
    p = Path(path)
    try:
        data = read_private(p, 4096, "signing key file")
    except FileNotFoundError:
        raise KeyFileError(f"signing key file {p} does not exist (create one with `hsv keygen {p}`)") from None
    except UnsafeFileError as exc:
        raise KeyFileError(str(exc)) from None
    if len(data) != KEY_LEN_BYTES:
        raise KeyFileError(f"signing key file {p} is {len(data)} bytes; a MAVLink 2 signing key is exactly "
                           f"{KEY_LEN_BYTES} bytes")
    return data


def key_id(data: bytes) -> str:
    """A short public name of a key (16 hex digits of SHA-256 over a label and the key): both machines
    log it at start, so a user can see that they hold the same key without showing the key itself."""
    return hashlib.sha256(b"hsv-hil key id\x00" + bytes(data)).hexdigest()[:16]
