"""`hsv keygen PATH`: a fresh 32-byte MAVLink 2 signing key, file mode 0600."""
from __future__ import annotations

import os
import sys

from fcs.icd.key_file import KeyFileError, generate_key_file
from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_OK

HELP = "Write a new 32-byte MAVLink 2 signing key to PATH (mode 0600); both processes take it with --key-file."


def add_arguments(p) -> None:
    p.add_argument("path", help="key file to create")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")


def main(args) -> int:
    if os.path.exists(args.path) and not args.force:
        print(f"hsv: error: {args.path} exists; refusing to overwrite a key (use --force)", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        os.makedirs(os.path.dirname(os.path.abspath(args.path)), exist_ok=True)
        path = generate_key_file(args.path, overwrite=args.force)
    except (KeyFileError, OSError) as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"wrote a 32-byte signing key to {path} (mode 0600); pass it to both processes with --key-file")
    return EXIT_OK
