"""UDP addresses of the links (IPv4, ADDR:PORT): parsed and checked once, for both processes.

Loopback (127.0.0.0/8) is the default everywhere. Any other IPv4 address is taken only when it is
given explicitly (`sim-bridge --bind`, `fcs --plant`, `--cross-channel`, ...), and then the link
must be signed: `signing_refusal` gives the one-line reason a process refuses to start without a key.
No names are resolved (no DNS at start-up, no surprise about which interface a name means): an
address is four decimal numbers. 0.0.0.0 (every interface) is refused for a peer and allowed for
a bind only when asked for explicitly.

`local_address_for(peer)` is the address of this machine's interface that the routing table uses to
reach `peer` (a UDP socket is connected, which sends nothing): a flight computer told
`--plant 10.200.0.1:14600` binds that interface's address, not every interface.
"""
from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass

LOOPBACK_HOST = "127.0.0.1"


class AddressError(ValueError):
    """An address that is not IPv4 ADDR:PORT (the message names the option and the value)."""


@dataclass(frozen=True)
class UdpAddress:
    """One IPv4 UDP address (host as dotted quad, port 0..65535; port 0 = any free port for a bind)."""

    host: str
    port: int

    @property
    def loopback(self) -> bool:
        return ipaddress.IPv4Address(self.host).is_loopback

    @property
    def wildcard(self) -> bool:
        return self.host == "0.0.0.0"

    def pair(self) -> tuple[str, int]:
        return self.host, self.port

    def __str__(self) -> str:
        return f"{self.host}:{self.port}"


def parse_host(text: str, what: str) -> str:
    """A dotted-quad IPv4 address (no names); AddressError naming `what` otherwise."""
    try:
        return str(ipaddress.IPv4Address(str(text).strip()))
    except ValueError:
        raise AddressError(f"{what}: {text!r} is not an IPv4 address (four numbers, e.g. 10.200.0.1; "
                           f"names are not resolved)") from None


def parse_address(text: str, what: str, *, default_host: str = LOOPBACK_HOST, default_port: int | None = None,
                  allow_port_zero: bool = True, allow_wildcard: bool = True) -> UdpAddress:
    """ADDR:PORT, ADDR (with default_port) or :PORT / PORT (with default_host) -> UdpAddress."""
    raw = str(text).strip()
    host_text, sep, port_text = raw.rpartition(":")
    if not sep:                             # no colon: a bare address or a bare port
        if raw.isdigit():
            host_text, port_text = default_host, raw
        else:
            host_text, port_text = raw, ""
    host = parse_host(host_text or default_host, what)
    if port_text == "":
        if default_port is None:
            raise AddressError(f"{what}: {text!r} has no port (expected ADDR:PORT, e.g. 10.200.0.1:14600)")
        port = default_port
    else:
        try:
            port = int(port_text, 10)
        except ValueError:
            raise AddressError(f"{what}: port {port_text!r} of {text!r} is not a number") from None
    lo = 0 if allow_port_zero else 1
    if not lo <= port <= 65535:
        raise AddressError(f"{what}: port {port} of {text!r} is not in [{lo}, 65535]")
    if host == "0.0.0.0" and not allow_wildcard:
        raise AddressError(f"{what}: 0.0.0.0 is not an address to send to; give the other machine's address")
    return UdpAddress(host, port)


def address_option(text: str | None, port: int | None, option: str, port_option: str, default_port: int,
                   *, peer: bool) -> UdpAddress:
    """The address an `--X ADDR:PORT` option and its older `--X-port PORT` form give together.

    Only `port`: loopback at that port (as before there were addresses). Only `text`: its address,
    its port or the other option's. Both with different ports: AddressError naming both.
    peer: the address is sent to (no port 0, no 0.0.0.0)."""
    if not text:
        p = default_port if port is None else int(port)
        return parse_address(f"{LOOPBACK_HOST}:{p}", port_option, allow_port_zero=not peer)
    a = parse_address(text, option, default_port=default_port if port is None else int(port),
                      allow_port_zero=not peer, allow_wildcard=not peer)
    if port is not None and int(port) != a.port:
        raise AddressError(f"{option} {a} and {port_option} {port} name different ports; give one of them")
    return a


def local_address_for(peer: UdpAddress) -> str:
    """The local interface address the routing table picks for `peer` (nothing is sent);
    AddressError if there is no route to it."""
    if peer.loopback:
        return LOOPBACK_HOST
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect((peer.host, peer.port or 9))
        except OSError as exc:
            raise AddressError(f"no route to {peer.host} from this machine ({exc.strerror}); check the "
                               f"address and the interface (ip route get {peer.host})") from None
        return s.getsockname()[0]


def signing_refusal(key_file: str | None, addresses: dict[str, UdpAddress | None]) -> str | None:
    """Why a process without a key must not start (one line), or None if it may.

    Every frame of the HIL link is signed, so a key is always needed; off loopback the message says
    that a network link is never run unsigned. `addresses`: option name -> address it uses."""
    if key_file:
        return None
    remote = [(name, a) for name, a in addresses.items() if a is not None and not a.loopback]
    if remote:
        name, a = remote[0]
        return (f"{name} {a} is not a loopback address: signing is mandatory off loopback and no --key-file "
                f"was given (make one with `hsv keygen PATH`, copy it to both machines with mode 0600)")
    return "--key-file is required: every frame of the link is signed (make one with `hsv keygen PATH`)"
