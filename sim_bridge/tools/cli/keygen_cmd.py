"""`hsv keygen PATH`: a fresh 32-byte MAVLink 2 signing key, file mode 0600.

The file is created new (O_CREAT|O_EXCL|O_NOFOLLOW): an existing path is refused, and --force puts a
new file in its place by rename (what was there, a symlink or another user's file, is not written).
A key kept for hand-started runs is also where both processes keep their replay state
(PATH.replay-1-1.json, PATH.replay-2-1.json: fcs.icd.replay_state), so a new run with the same key
refuses every frame of an earlier one.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

from fcs.icd.key_file import KeyFileError, generate_key_file, write_key_file
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_OK

HELP = "Write a new 32-byte MAVLink 2 signing key to PATH (mode 0600); both processes take it with --key-file."


def add_arguments(p) -> None:
    p.add_argument("path", help="key file to create")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument("--from-passphrase", action="store_true",
                   help="read a passphrase from standard input and write SHA-256(passphrase), the key MAVProxy's "
                        "`signing key PASSPHRASE` uses (for the ground-station port's --gcs-key-file; weaker than "
                        "a random key: use a long passphrase, never for the HIL link)")


def main(args) -> int:
    if os.path.lexists(args.path) and not args.force:
        print(f"hsv: error: {args.path} exists; refusing to overwrite a key (use --force)", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        os.makedirs(os.path.dirname(os.path.abspath(args.path)), mode=0o700, exist_ok=True)
        if args.from_passphrase:
            path = _passphrase_key_file(args.path, args.force)
        else:
            path = generate_key_file(args.path, overwrite=args.force)
    except (KeyFileError, OSError) as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"wrote a 32-byte signing key to {path} (mode 0600); pass it to both processes with --key-file "
          f"(they keep their replay state beside it: a new run refuses every frame of an earlier one)"
          if not args.from_passphrase else
          f"wrote SHA-256 of the passphrase to {path} (mode 0600): sim-bridge --gcs-key-file {path}, "
          f"MAVProxy: signing key PASSPHRASE")
    return EXIT_OK


def _passphrase_key_file(path: str, overwrite: bool):
    """SHA-256 of the first line of standard input, mode 0600 (as MAVProxy's signing module derives it)."""
    phrase = sys.stdin.readline().rstrip("\n")
    if len(phrase) < 8 or not phrase.isascii():
        raise KeyFileError("the passphrase must be at least 8 ASCII characters (read from standard input)")
    return write_key_file(Path(path), hashlib.sha256(phrase.encode("ascii")).digest(), overwrite)
