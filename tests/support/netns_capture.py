"""A packet capture on one interface (run inside its namespace, as root): what went over the wire.

    python netns_capture.py IFNAME OUT.json READY_FILE

Reads every frame of IFNAME (AF_PACKET, both directions) until SIGTERM/SIGINT, then writes OUT.json:
    {"frames": N, "by_pair": {"udp 10.200.0.2>10.200.0.1": n, "arp 10.200.0.1>10.200.0.2": n, ...},
     "max_udp_payload": bytes, "other": n}
READY_FILE appears once the socket is bound (the test starts the run after it). Standard library only.
"""
from __future__ import annotations

import json
import signal
import socket
import struct
import sys

ETH_P_ALL = 0x0003


def _ip(b: bytes) -> str:
    return socket.inet_ntoa(b)


def main(ifname: str, out: str, ready: str) -> int:
    sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    sock.bind((ifname, 0))
    sock.settimeout(0.2)
    stop = []
    for s in (signal.SIGTERM, signal.SIGINT):
        signal.signal(s, lambda *_: stop.append(1))
    with open(ready, "w") as fh:
        fh.write("{}")
    frames, other, max_udp = 0, 0, 0
    pairs: dict[str, int] = {}
    while not stop:
        try:
            pkt = sock.recv(65536)
        except (socket.timeout, InterruptedError):
            continue
        frames += 1
        ethertype = struct.unpack_from("!H", pkt, 12)[0]
        if ethertype == 0x0800 and len(pkt) >= 34:
            ihl = (pkt[14] & 0x0F) * 4
            proto = pkt[23]
            name = {17: "udp", 6: "tcp", 1: "icmp"}.get(proto, f"ip{proto}")
            key = f"{name} {_ip(pkt[26:30])}>{_ip(pkt[30:34])}"
            pairs[key] = pairs.get(key, 0) + 1
            if proto == 17 and len(pkt) >= 14 + ihl + 8:
                udp_len = struct.unpack_from("!H", pkt, 14 + ihl + 4)[0]
                max_udp = max(max_udp, udp_len - 8)
        elif ethertype == 0x0806 and len(pkt) >= 42:
            key = f"arp {_ip(pkt[28:32])}>{_ip(pkt[38:42])}"
            pairs[key] = pairs.get(key, 0) + 1
        else:
            other += 1
    with open(out, "w") as fh:
        json.dump({"frames": frames, "by_pair": pairs, "max_udp_payload": max_udp, "other": other}, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
