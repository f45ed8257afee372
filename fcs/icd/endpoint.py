"""Non-blocking UDP endpoint of the MAVLink link (127.0.0.1 by default): the socket mechanics, once.

Receiving writes every datagram into one preallocated 64 KiB bytearray `rx_buf` (larger than any UDP
datagram, so nothing is silently cut; the codec rejects anything that is not exactly one frame). The
data is valid until the next receive.
  recv_nowait()         reads at most ONE datagram: its length, NONE (-1: nothing pending) or SKIPPED
                        (-2: one was read and dropped here: a foreign source of a locked peer, an error)
  drain(handle, budget) handle(n) for each pending datagram, at most `budget` reads (SKIPPED ones count):
                        a flood costs a bounded time per cycle; the excess stays in the kernel queue
                        (`budget_exhausted` counts the calls that stopped at the budget)
  recv_wait(timeout_s)  waits up to timeout_s for a datagram for us (lockstep)

Budgets and buffer (stated): a cycle reads at most RX_PER_CYCLE = 32 datagrams (32 times the peer's
1 kHz rate; about 60-100 us of a core at most); the receive buffer is RCVBUF_BYTES = 128 KiB, which
Linux doubles to 256 KiB of buffer accounting: about 300 small datagrams, 0.2-0.3 s of the peer's
traffic. Small on purpose: after a stall of the receiver, the queue holds little that is stale.

Peer-address rule: a side that does not know its peer (the plant) learns it from the first valid
signed message: the caller decodes the datagram and, if the codec says it is authentic, calls
`adopt_source()`. Until then `send()` sends nothing (counted in `send_no_peer`). A peer that changes
address (a restarted flight computer) is followed only on an authentic, fresh message from the new
address (counted in `peer_changes`). With `lock_peer=True` the first learned (or set) peer is kept
for good, and the kernel enforces it: a socket filter (fcs.icd.socket_filter) drops every datagram of
another source before it is queued. `restrict_to_peer(on)` does the same for an unlocked endpoint
while its peer is known to be alive (the plant, while valid commands flow).

Counters (plain ints): datagrams_in/out, bytes_in/out, send_errors, send_no_peer, recv_errors,
foreign_in (other sources dropped here), others_in (datagrams from other sources than the peer handed
to the caller), budget_exhausted, read_at_close, and `kernel_drops`: datagrams the kernel dropped at
this socket, the filter's and a full queue's. Linux reports that counter with each datagram read
after a drop (SO_RXQ_OVFL); `read_kernel_drops()` reads the socket's line of /proc/net/udp (exact,
off the hot path: about 30 us). Per-source counts in `sources` (at most MAX_SOURCES addresses, the
rest in `sources_overflow`).

Arrival times: with `rx_timestamps=True` every receive also reads the kernel's arrival stamp
(SO_TIMESTAMPNS, CLOCK_REALTIME) and converts it to CLOCK_MONOTONIC in `rx_mono_ns` (now on the
monotonic clock minus the datagram's age on the wall clock: right whatever the wall clock did before,
a step or a slew), so latency measured on arrival does not include the time the receiving process took
to wake up.
"""
from __future__ import annotations

import os
import select
import socket
import struct
import time

from fcs.icd import socket_filter
from fcs.runtime.executive.clock import monotonic_ns

RX_BUF_BYTES = 65536
RCVBUF_BYTES = 128 * 1024
RX_PER_CYCLE = 32
MAX_SOURCES = 16
NONE = -1
SKIPPED = -2
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux values; Python does not export them
SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)
_TIMESPEC = struct.Struct("qq")
_U32 = struct.Struct("I")
_ANC_BYTES = socket.CMSG_SPACE(_TIMESPEC.size) + socket.CMSG_SPACE(_U32.size)


class UdpEndpoint:
    """One bound UDP socket (non-blocking) with a preallocated receive buffer."""

    def __init__(self, port: int = 0, host: str = "127.0.0.1", peer: tuple[str, int] | None = None,
                 lock_peer: bool = False, rcvbuf_bytes: int = RCVBUF_BYTES, rx_timestamps: bool = False,
                 what: str = "UDP") -> None:
        self._sock = _bound_socket(host, port, rcvbuf_bytes, what)
        self._poll = select.poll()
        self._poll.register(self._sock.fileno(), select.POLLIN)
        self.rx_buf = bytearray(RX_BUF_BYTES)
        self._bufs = [self.rx_buf]
        self.address: tuple[str, int] = self._sock.getsockname()
        self.rcvbuf_bytes = self._sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)  # as the kernel counts it
        self.lock_peer = lock_peer
        self.peer: tuple[str, int] | None = None
        self.filtering = False          # the kernel admits the peer's datagrams only
        self.last_source: tuple[str, int] | None = None
        self.datagrams_in = self.bytes_in = self.datagrams_out = self.bytes_out = 0
        self.send_errors = self.send_no_peer = self.recv_errors = 0
        self.foreign_in = self.others_in = self.peer_changes = 0
        self.kernel_drops = self.budget_exhausted = self.read_at_close = 0
        self.sources: dict[tuple[str, int], int] = {}
        self.sources_overflow = 0
        self.rx_mono_ns = 0
        self._rx_ts = False
        if rx_timestamps:
            try:
                self._sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
                self._rx_ts = True
            except OSError:
                self._rx_ts = False  # no kernel stamps: rx_mono_ns falls back to the read time
        if peer is not None:
            self.set_peer(peer)

    @property
    def port(self) -> int:
        """The bound port (useful with port=0)."""
        return self.address[1]

    # -- the peer -------------------------------------------------------------------------------
    def set_peer(self, peer: tuple[str, int]) -> None:
        """Send to this address from now on (the flight computer knows the plant's address)."""
        host, port = peer
        self.peer = (socket.gethostbyname(host), int(port))
        if self.lock_peer:
            self.restrict_to_peer(True)

    def adopt_source(self) -> bool:
        """Make the source of the last received datagram the peer; call only after the codec
        found that datagram authentic. Returns True if the peer changed."""
        src = self.last_source
        if src is None or src == self.peer:
            return False
        if self.peer is not None:
            if self.lock_peer:
                return False
            self.peer_changes += 1
        self.set_peer(src)
        return True

    def restrict_to_peer(self, on: bool) -> bool:
        """Let the kernel admit the peer's datagrams only (on), or every source again (off).
        A system call on a change only; returns True if the state changed."""
        if on == self.filtering or (on and self.peer is None):
            return False
        if on:
            try:
                socket_filter.attach_peer_only(self._sock, self.peer)
            except OSError:
                return False  # no socket filters here: the budgets still bound a flood's cost
        else:
            socket_filter.detach(self._sock)
        self.filtering = on
        return True

    # -- sending --------------------------------------------------------------------------------
    def send(self, frame) -> bool:
        """Send one datagram to the peer without blocking; False (and counted) if not sent."""
        peer = self.peer
        if peer is None:
            self.send_no_peer += 1
            return False
        return self.send_to(frame, peer)

    def send_to(self, frame, dest: tuple[str, int]) -> bool:
        """Send one datagram to `dest` without blocking; False (and counted) if not sent."""
        try:
            n = self._sock.sendto(frame, dest)
        except OSError:  # includes BlockingIOError (socket buffer full)
            self.send_errors += 1
            return False
        self.datagrams_out += 1
        self.bytes_out += n
        return True

    # -- receiving ------------------------------------------------------------------------------
    def recv_nowait(self) -> int:
        """Read at most one datagram: its length (data in rx_buf), NONE if none is pending, or
        SKIPPED if one was read and dropped here (foreign source of a locked peer, receive error)."""
        try:
            n, anc, _flags, src = self._sock.recvmsg_into(self._bufs, _ANC_BYTES)
        except BlockingIOError:
            return NONE
        except OSError:  # e.g. ECONNREFUSED reported from an earlier send
            self.recv_errors += 1
            return SKIPPED
        stamped = False
        for level, kind, data in anc:
            if kind == SO_RXQ_OVFL and level == socket.SOL_SOCKET:
                self.kernel_drops = _U32.unpack_from(data)[0]
            elif kind == SO_TIMESTAMPNS and level == socket.SOL_SOCKET:
                sec, nsec = _TIMESPEC.unpack_from(data)
                self.rx_mono_ns = monotonic_ns() - (time.time_ns() - (sec * 1_000_000_000 + nsec))
                stamped = True
        if self._rx_ts and not stamped:
            self.rx_mono_ns = monotonic_ns()
        sources = self.sources
        if src in sources:
            sources[src] += 1
        elif len(sources) < MAX_SOURCES:
            sources[src] = 1
        else:
            self.sources_overflow += 1
        if src != self.peer:
            if self.lock_peer and self.peer is not None:
                self.foreign_in += 1
                return SKIPPED
            self.others_in += 1
        self.last_source = src
        self.datagrams_in += 1
        self.bytes_in += n
        return n

    def drain(self, handle, budget: int = RX_PER_CYCLE) -> int:
        """handle(n) for each datagram pending now, reading at most `budget` (SKIPPED ones count;
        0: no limit, for tests); returns how many were handled."""
        done = reads = 0
        while budget <= 0 or reads < budget:
            n = self.recv_nowait()
            if n == NONE:
                return done
            reads += 1
            if n >= 0:
                handle(n)
                done += 1
        self.budget_exhausted += 1
        return done

    def recv_wait(self, timeout_s: float, spin_s: float = 0.0) -> int:
        """Like recv_nowait, but waits up to timeout_s [s] for a datagram for us; NONE on timeout.

        spin_s [s]: first poll without blocking for this long (lockstep: the answer usually comes
        within ~100 us, and a sleeping process wakes slowly on a VM), then block in poll(). Skipped
        datagrams never extend the wait: the deadline is checked after each one.
        """
        n = self.recv_nowait()
        if n >= 0 or timeout_s <= 0.0:
            return n if n >= 0 else NONE
        now = time.monotonic()
        deadline = now + timeout_s
        spin_end = now + min(spin_s, timeout_s)
        while True:
            now = time.monotonic()
            if now >= deadline:
                return NONE
            if now >= spin_end:
                self._poll.poll((deadline - now) * 1000.0)
            n = self.recv_nowait()
            if n >= 0:
                return n

    def pending(self) -> bool:
        """Is a datagram waiting (without reading it)?"""
        return bool(self._poll.poll(0))

    def drain_at_close(self, limit: int = 1_000_000) -> int:
        """Read and count (without handling) what is still queued; returns how many."""
        k = 0
        while k < limit and self.recv_nowait() != NONE:
            k += 1
        self.read_at_close += k
        return k

    def read_kernel_drops(self) -> int:
        """The socket's drop counter from /proc/net/udp (exact, also for drops no later datagram
        reported); updates and returns `kernel_drops`."""
        try:
            inode = b"%d" % os.fstat(self._sock.fileno()).st_ino
            with open("/proc/net/udp", "rb") as fh:
                for line in fh:
                    cols = line.split()
                    if len(cols) > 12 and cols[9] == inode:
                        drops = int(cols[-1])
                        if drops > self.kernel_drops:
                            self.kernel_drops = drops
                        break
        except (OSError, ValueError):
            pass
        return self.kernel_drops

    def summary(self) -> dict:
        """The socket's figures, for a process summary."""
        self.read_kernel_drops()
        top = sorted(self.sources.items(), key=lambda kv: -kv[1])
        return {"port": self.port, "rcvbuf_bytes": self.rcvbuf_bytes, "rx_per_cycle": RX_PER_CYCLE,
                "peer_only_filter": self.filtering, "datagrams_in": self.datagrams_in,
                "datagrams_out": self.datagrams_out, "kernel_drops": self.kernel_drops,
                "foreign_dropped": self.foreign_in, "from_other_sources": self.others_in,
                "budget_exhausted": self.budget_exhausted, "read_at_close": self.read_at_close,
                "recv_errors": self.recv_errors, "send_errors": self.send_errors,
                "sources": {f"{h}:{p}": n for (h, p), n in top}, "sources_overflow": self.sources_overflow}

    def fileno(self) -> int:
        """The socket's file descriptor (for an external poll loop)."""
        return self._sock.fileno()

    def close(self) -> None:
        """Close the socket (idempotent)."""
        if self._sock.fileno() >= 0:
            try:
                self._poll.unregister(self._sock.fileno())
            except (KeyError, ValueError):
                pass
            self._sock.close()

    def __enter__(self) -> "UdpEndpoint":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _bound_socket(host: str, port: int, rcvbuf_bytes: int, what: str) -> socket.socket:
    """A non-blocking UDP socket bound to host:port, with its receive buffer and drop reports set."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for opt, value in ((socket.SO_RCVBUF, rcvbuf_bytes), (SO_RXQ_OVFL, 1)):
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, value)
        except OSError:
            pass  # best effort: the kernel may cap the buffer; without drop reports /proc/net/udp still counts
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise OSError(exc.errno, f"{what}: cannot bind UDP {host}:{port}: {exc.strerror}") from None
    sock.setblocking(False)
    return sock


class DatagramRates:
    """Received and sent datagram rates of an endpoint over the caller's period [Hz] (off the hot path)."""

    __slots__ = ("ep", "rx_hz", "tx_hz", "_rx_prev", "_tx_prev")

    def __init__(self, ep: UdpEndpoint) -> None:
        self.ep = ep
        self.rx_hz = self.tx_hz = 0.0
        self._rx_prev = self._tx_prev = 0

    def update(self, period_s: float) -> None:
        ep = self.ep
        self.rx_hz = (ep.datagrams_in - self._rx_prev) / period_s
        self.tx_hz = (ep.datagrams_out - self._tx_prev) / period_s
        self._rx_prev, self._tx_prev = ep.datagrams_in, ep.datagrams_out
