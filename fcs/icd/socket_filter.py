"""A kernel socket filter (classic BPF, Linux SO_ATTACH_FILTER) that admits one source address only.

Attached to a UDP socket, the program runs in the kernel before a datagram is queued: datagrams
from the peer (IPv4 address and UDP port) are queued as usual, every other one is dropped there,
at no cost to the receiving process, and counted in the socket's drop counter (the one SO_RXQ_OVFL
and /proc/net/udp report; fcs.icd.endpoint reads both). A flood from any other address therefore
never takes a place in the receive queue in front of the peer's datagrams, and never costs the
receiver a system call. Spoofing the peer's source address on loopback needs raw sockets (root).

The program (5 instructions; a UDP socket's filter sees the packet from its UDP header on, the IP
header at SKF_NET_OFF):
    ld  [SKF_NET_OFF + 12]      source IPv4 address
    jne #peer_ip, drop
    ldh [0]                     UDP source port
    jne #peer_port, drop
    ret #KEEP_ALL               queue the whole datagram
  drop:
    ret #0
"""
from __future__ import annotations

import ctypes
import socket
import struct

SO_ATTACH_FILTER = getattr(socket, "SO_ATTACH_FILTER", 26)   # Linux values
SO_DETACH_FILTER = getattr(socket, "SO_DETACH_FILTER", 27)
SKF_NET_OFF = -0x100000
_LD_W_ABS, _LD_H_ABS, _JEQ_K, _RET_K = 0x20, 0x28, 0x15, 0x06
KEEP_ALL = 0x40000          # bytes to keep: more than any UDP datagram
_INSN = struct.Struct("HBBI")


def _insn(code: int, jt: int, jf: int, k: int) -> bytes:
    return _INSN.pack(code, jt, jf, k & 0xFFFFFFFF)


def peer_only_program(peer: tuple[str, int]) -> bytes:
    """The filter program (struct sock_filter[]) admitting datagrams from `peer` (host, port) only."""
    ip = struct.unpack("!I", socket.inet_aton(peer[0]))[0]
    return b"".join((
        _insn(_LD_W_ABS, 0, 0, SKF_NET_OFF + 12),
        _insn(_JEQ_K, 0, 3, ip),
        _insn(_LD_H_ABS, 0, 0, 0),
        _insn(_JEQ_K, 0, 1, int(peer[1])),
        _insn(_RET_K, 0, 0, KEEP_ALL),
        _insn(_RET_K, 0, 0, 0),
    ))


def attach_peer_only(sock: socket.socket, peer: tuple[str, int]) -> None:
    """Attach (or replace) the peer-only filter on `sock`; OSError if the kernel refuses it."""
    program = peer_only_program(peer)
    buf = ctypes.create_string_buffer(program, len(program))
    fprog = struct.pack("HL", len(program) // _INSN.size, ctypes.addressof(buf))  # struct sock_fprog
    sock.setsockopt(socket.SOL_SOCKET, SO_ATTACH_FILTER, fprog)  # the kernel copies the program


def detach(sock: socket.socket) -> None:
    """Remove the filter (every source is queued again); no error if there was none."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, SO_DETACH_FILTER, 0)
    except OSError:
        pass
