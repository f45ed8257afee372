"""Seeded UDP fault proxy between the flight computer (fcs) and the plant.

The plant is on 127.0.0.1 (the proxy runs beside it); the listen socket is on 127.0.0.1 too, or on
another IPv4 address of this machine by explicit choice (``listen_host``: a flight computer on another
machine sends to the proxy across the network, as to the plant).

Topology::

    fcs  --->  listen socket (listen_port)  [up: fcs->plant faults]   plant-side socket  --->  plant
    fcs  <---  listen socket                [down: plant->fcs faults] plant-side socket  <---  plant

The fcs sends to ``listen_port`` believing it is the plant. The proxy forwards from a second
socket (``plant_side_port``) connected to ``plant_addr``, so the plant sees the proxy as its peer
and the kernel discards datagrams from anyone else. The fcs address is learned from the first
datagram on the listen socket, which is then connected to it (later datagrams from other senders
are discarded by the kernel; restart the proxy if the fcs restarts on a new port). Plant->fcs
datagrams that arrive before the fcs is known are dropped (``dropped_no_peer``); pass
``fcs_port`` when the plant may talk first, so the fcs address is fixed from the start.

Time origin for outage windows: the arrival of the first datagram in either direction
(``origin_ns=None``, default), or an explicit ``time.monotonic_ns()`` value (``origin_ns=N``;
CLOCK_MONOTONIC is system-wide, so another process can choose it). Outages are judged by a
datagram's arrival time at the proxy.

The loop never spins: it blocks in ``select`` with a timeout equal to the earliest release time
in the delay queue / reorder hold (rounded up to 1 us), or indefinitely when idle.
"""

from __future__ import annotations

import select
import socket
import time
from typing import Callable

from sim_bridge.tools.faults.direction_pipeline import DirectionPipeline, direction_rng
from sim_bridge.tools.faults.spec import FaultSpec, format_fault_spec

LOOPBACK = "127.0.0.1"
DEFAULT_SOCKET_BUFFER_BYTES = 1 << 20
_DRAIN_MAX_DATAGRAMS = 256  # per socket per wakeup, so one direction cannot starve the other


def _check_port(name: str, port: int, allow_zero: bool) -> None:
    low = 0 if allow_zero else 1
    if isinstance(port, bool) or not isinstance(port, int) or not low <= port <= 65535:
        raise ValueError(f"{name} must be an integer in [{low}, 65535], got {port!r}")


def _udp_socket(port: int, buffer_bytes: int, host: str = LOOPBACK) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, buffer_bytes)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, buffer_bytes)
        sock.bind((host, port))
    except OSError:
        sock.close()
        raise
    return sock


def _check_arguments(spec, listen_port, plant_addr, plant_side_port, fcs_port, origin_ns) -> None:
    """FaultProxy's arguments: TypeError / ValueError naming the first that cannot be used."""
    if not isinstance(spec, FaultSpec):
        raise TypeError(f"spec must be a FaultSpec, got {type(spec).__name__}")
    _check_port("listen_port", listen_port, allow_zero=True)
    _check_port("plant_side_port", plant_side_port, allow_zero=True)
    if fcs_port is not None:
        _check_port("fcs_port", fcs_port, allow_zero=False)
    if not (isinstance(plant_addr, tuple) and len(plant_addr) == 2):
        raise ValueError(f"plant_addr must be (host, port), got {plant_addr!r}")
    if plant_addr[0] != LOOPBACK:
        raise ValueError(f"plant_addr host must be {LOOPBACK} (loopback only), got {plant_addr[0]!r}")
    _check_port("plant port", plant_addr[1], allow_zero=False)
    if origin_ns is not None and (isinstance(origin_ns, bool) or not isinstance(origin_ns, int)):
        raise ValueError(f"origin_ns must be an int (monotonic ns) or None, got {origin_ns!r}")


class FaultProxy:
    """Two-socket UDP proxy applying ``spec`` independently to each direction."""

    def __init__(
        self,
        spec: FaultSpec,
        listen_port: int,
        plant_addr: tuple[str, int],
        *,
        plant_side_port: int = 0,
        fcs_port: int | None = None,
        origin_ns: int | None = None,
        queue_capacity: int = 2048,
        max_datagram_bytes: int = 2048,
        socket_buffer_bytes: int = DEFAULT_SOCKET_BUFFER_BYTES,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        listen_host: str = LOOPBACK,
    ) -> None:
        _check_arguments(spec, listen_port, plant_addr, plant_side_port, fcs_port, origin_ns)
        self.spec = spec
        self.plant_addr = plant_addr
        self._clock_ns = clock_ns
        self._origin_ns = origin_ns
        self._origin_mode = "first-datagram" if origin_ns is None else "explicit"
        self._fcs_addr: tuple[str, int] | None = None
        self._stop_requested = False
        self._sockets: list[socket.socket] = []
        self._open_sockets(listen_port, plant_side_port, socket_buffer_bytes, listen_host)
        self._listen_port = self._listen.getsockname()[1]
        self._plant_side_port = self._plant.getsockname()[1]
        pipeline_kwargs = dict(queue_capacity=queue_capacity, max_datagram_bytes=max_datagram_bytes)
        self.up = DirectionPipeline(spec.up, direction_rng(spec.seed, "up"), send=self._plant.send, **pipeline_kwargs)
        self.down = DirectionPipeline(spec.down, direction_rng(spec.seed, "down"), send=None, **pipeline_kwargs)
        self._rlist = [self._listen, self._plant, self._wake_r]
        if fcs_port is not None:
            self._learn_fcs((listen_host, fcs_port))

    def _open_sockets(self, listen_port: int, plant_side_port: int, socket_buffer_bytes: int,
                      listen_host: str) -> None:
        """The fcs-side socket (listen_host:listen_port), the plant-side one (connected to the plant) and
        the wake-up pair; all closed again if one cannot be opened (the OSError is raised)."""
        try:
            self._listen = _udp_socket(listen_port, socket_buffer_bytes, listen_host)
            self._sockets.append(self._listen)
            self._plant = _udp_socket(plant_side_port, socket_buffer_bytes)
            self._sockets.append(self._plant)
            self._plant.connect(self.plant_addr)
            self._wake_r, self._wake_w = socket.socketpair()
            self._sockets += [self._wake_r, self._wake_w]
            self._wake_r.setblocking(False)
            self._wake_w.setblocking(False)
        except OSError:
            self.close()
            raise

    # ------------------------------------------------------------- properties
    @property
    def listen_port(self) -> int:
        """Port the fcs sends to (bound; resolved if 0 was requested)."""
        return self._listen_port

    @property
    def plant_side_port(self) -> int:
        """Source port the plant sees the proxy's datagrams come from."""
        return self._plant_side_port

    @property
    def fcs_addr(self) -> tuple[str, int] | None:
        """Address learned from the first fcs datagram, or None before it."""
        return self._fcs_addr

    @property
    def stop_requested(self) -> bool:
        """True once ``stop()`` has been called."""
        return self._stop_requested

    # ------------------------------------------------------------------- loop
    def poll_once(self, max_wait_s: float | None) -> None:
        """Block until traffic, a release deadline, a wakeup, or ``max_wait_s`` (None = no limit)."""
        timeout_s = max_wait_s
        deadline_ns = self.up.next_deadline_ns()
        down_deadline_ns = self.down.next_deadline_ns()
        if down_deadline_ns is not None and (deadline_ns is None or down_deadline_ns < deadline_ns):
            deadline_ns = down_deadline_ns
        if deadline_ns is not None:
            wait_ns = deadline_ns - self._clock_ns()
            wait_s = ((wait_ns + 999) // 1000) / 1e6 if wait_ns > 0 else 0.0
            if timeout_s is None or wait_s < timeout_s:
                timeout_s = wait_s
        readable, _, _ = select.select(self._rlist, (), (), timeout_s)
        for sock in readable:
            if sock is self._listen:
                self._drain_side(sock, self.up, self.down)
            elif sock is self._plant:
                self._drain_side(sock, self.down, self.up)
            else:
                self._drain_wakeups()
        now_ns = self._clock_ns()
        self.up.release_due(now_ns)
        self.down.release_due(now_ns)

    def serve_until_stopped(self) -> None:
        """Run ``poll_once`` until ``stop()`` is called (e.g. from another thread)."""
        while not self._stop_requested:
            self.poll_once(None)

    def stop(self) -> None:
        """Ask ``serve_until_stopped`` to return; safe from another thread or a signal handler."""
        self._stop_requested = True
        try:
            self._wake_w.send(b"\0")
        except OSError:
            pass  # wake buffer full (a wakeup is already pending) or already closed

    def _since_origin_ns(self, now_ns: int) -> int:
        if self._origin_ns is None:
            self._origin_ns = now_ns
        return now_ns - self._origin_ns

    def _drain_side(self, sock: socket.socket, pipe: DirectionPipeline,
                    reverse: DirectionPipeline) -> None:
        """Receive what ``sock`` holds (at most _DRAIN_MAX_DATAGRAMS) into ``pipe``.

        An ICMP port-unreachable reported on ``sock`` is about the destination of the other
        direction (``reverse``), which sends through the same socket: the fcs port was closed
        when we sent to it (listen socket), or nothing listens on the plant port yet.
        """
        learn = sock is self._listen and self._fcs_addr is None
        budget = _DRAIN_MAX_DATAGRAMS
        while budget:
            budget -= 1
            try:
                if learn:
                    nbytes, addr = sock.recvfrom_into(pipe.rx_buffer(), 0, socket.MSG_DONTWAIT)
                    self._learn_fcs(addr)
                    learn = False
                else:
                    nbytes = sock.recv_into(pipe.rx_buffer(), 0, socket.MSG_DONTWAIT)
            except BlockingIOError:
                return
            except ConnectionRefusedError:
                reverse.stats.peer_unreachable += 1
                continue
            now_ns = self._clock_ns()
            pipe.on_datagram(nbytes, now_ns, self._since_origin_ns(now_ns))
            pipe.release_due(now_ns)

    def _learn_fcs(self, addr: tuple[str, int]) -> None:
        self._fcs_addr = (addr[0], addr[1])
        self._listen.connect(self._fcs_addr)
        self.down.set_sender(self._listen.send)

    def _drain_wakeups(self) -> None:
        try:
            while self._wake_r.recv(512):
                pass
        except (BlockingIOError, InterruptedError):
            pass

    # ------------------------------------------------------------------ stats
    def stats(self) -> dict:
        """JSON-ready snapshot: per-direction counters under "up" / "down" plus link metadata."""
        since_s = None
        if self._origin_ns is not None:
            since_s = (self._clock_ns() - self._origin_ns) / 1e9
        return {
            "spec": format_fault_spec(self.spec),
            "seed": self.spec.seed,
            "origin": self._origin_mode,
            "since_origin_s": since_s,
            "listen_port": self.listen_port,
            "plant_side_port": self.plant_side_port,
            "plant_addr": list(self.plant_addr),
            "fcs_addr": list(self._fcs_addr) if self._fcs_addr else None,
            "up": self.up.counters(),
            "down": self.down.counters(),
        }

    # -------------------------------------------------------------- lifecycle
    def close(self) -> None:
        """Close all sockets; datagrams still queued are discarded."""
        for sock in self._sockets:
            sock.close()
        self._sockets = []

    def __enter__(self) -> "FaultProxy":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
