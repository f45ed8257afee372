"""A third machine on the bench network that attacks the plant's address without the run's key.

    python intruder.py HOST PORT TLOG OUT.json START_FILE STOP_FILE

Sends, paced (25 datagrams, then 5 ms: at most 5,000 a second), until STOP_FILE exists: frames signed with a key of its own
(bad signature), the same stripped of their signature (unsigned), junk (not MAVLink) and, once TLOG
(a sniffer's capture of the link: the run's traffic.tlog) holds commands, replays of the flight
computer's own signed commands. START_FILE appears at the first send. OUT.json: counts by kind.
"""
from __future__ import annotations

import json
import os
import socket
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hostile import D, Hostile  # noqa: E402

from sim_bridge.tools.cli.tlog_reader import iter_records  # noqa: E402

ACTUATOR_ID = D.MAVLink_hsv_actuator_message.id


def captured_commands(tlog: Path) -> list[bytes]:
    """The flight computer's signed commands in a capture of the link (what a sniffer sees)."""
    try:
        data = tlog.read_bytes()
    except OSError:
        return []
    return [bytes(r.frame) for r in iter_records(data, allow_truncated=True)
            if int.from_bytes(r.frame[7:10], "little") == ACTUATOR_ID]


def main(host: str, port: str, tlog: str, out: str, start: str, stop: str) -> int:
    h = Hostile(os.urandom(32), to_plant=True)      # not the run's key: the intruder never had it
    sent = {"bad_signature": 0, "unsigned": 0, "not_mavlink": 0, "replay": 0}
    captured: list[bytes] = []
    i = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        Path(start).write_text("{}")
        while not os.path.exists(stop):
            if i % 500 == 0 and len(captured) < 2000:
                captured = captured_commands(Path(tlog))
            kinds = ("bad_signature", "unsigned", "not_mavlink") + (("replay",) if captured else ())
            kind = kinds[i % len(kinds)]
            frame = captured[i % len(captured)] if kind == "replay" else h.make(kind, step=10**6 + i)
            try:
                sock.sendto(frame, (host, int(port)))
                sent[kind] += 1
            except OSError:
                pass
            i += 1
            if i % 25 == 0:
                time.sleep(0.005)
    Path(out).write_text(json.dumps(sent))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:7]))
