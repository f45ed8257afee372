"""Non-blocking UDP endpoint of the MAVLink link (127.0.0.1 by default).

Receiving writes every datagram into one preallocated 64 KiB bytearray `rx_buf` (larger than
any UDP datagram, so nothing is silently cut; the codec rejects anything that is not exactly
one frame). `recv_nowait()` returns the length of the next pending datagram or -1;
`recv_wait(timeout_s)` blocks up to timeout_s (for lockstep). The data is valid until the next
receive.

Peer-address rule: a side that does not know its peer (the plant) learns it from the first
valid signed message: the caller decodes the datagram and, if the codec says it is authentic
(reasons.is_authentic: ACCEPTED or OTHER), calls `adopt_source()`. Until then `send()` sends
nothing (counted in `send_no_peer`). A peer that changes address (e.g. a restarted flight
computer on a new ephemeral port) is followed only on an authentic, fresh message from the new
address; each change is counted in `peer_changes` so the process can report it. With
`lock_peer=True` the first learned (or set) peer is kept for good: datagrams from any other
address are dropped before decoding and counted in `foreign_in`.

Counters are plain ints: datagrams_in/out, bytes_in/out, send_errors, send_no_peer,
recv_errors, foreign_in, peer_changes.

Arrival times: with `rx_timestamps=True` every receive also reads the kernel's arrival stamp
(SO_TIMESTAMPNS, CLOCK_REALTIME) and converts it to CLOCK_MONOTONIC in `rx_mono_ns`, so latency
measured on arrival does not include the time the receiving process took to wake up. Call
`refresh_clock_offset()` now and then (e.g. at 1 Hz) to follow slews of the wall clock.
"""
from __future__ import annotations

import select
import socket
import struct
import time

RX_BUF_BYTES = 65536
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux value; Python does not export it
_TIMESPEC = struct.Struct("qq")


class UdpEndpoint:
    """One bound UDP socket (non-blocking) with a preallocated receive buffer."""

    def __init__(self, port: int = 0, host: str = "127.0.0.1", peer: tuple[str, int] | None = None,
                 lock_peer: bool = False, rcvbuf_bytes: int = 1 << 20, rx_timestamps: bool = False) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf_bytes)
        except OSError:
            pass  # best effort: the kernel may cap it
        try:
            self._sock.bind((host, port))
        except OSError as exc:
            self._sock.close()
            raise OSError(exc.errno, f"cannot bind UDP {host}:{port}: {exc.strerror}") from None
        self._sock.setblocking(False)
        self._poll = select.poll()
        self._poll.register(self._sock.fileno(), select.POLLIN)
        self.rx_buf = bytearray(RX_BUF_BYTES)
        self.address: tuple[str, int] = self._sock.getsockname()
        self.lock_peer = lock_peer
        self.peer: tuple[str, int] | None = None
        self.last_source: tuple[str, int] | None = None
        self.datagrams_in = 0
        self.bytes_in = 0
        self.datagrams_out = 0
        self.bytes_out = 0
        self.send_errors = 0
        self.send_no_peer = 0
        self.recv_errors = 0
        self.foreign_in = 0
        self.peer_changes = 0
        self.rx_mono_ns = 0
        self._rx_ts = False
        self._rt_minus_mono_ns = 0
        self._bufs = [self.rx_buf]
        if rx_timestamps:
            try:
                self._sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
                self._rx_ts = True
                self.refresh_clock_offset()
            except OSError:
                self._rx_ts = False  # no kernel stamps: rx_mono_ns falls back to the read time
        if peer is not None:
            self.set_peer(peer)

    def refresh_clock_offset(self) -> None:
        """Re-measure CLOCK_REALTIME - CLOCK_MONOTONIC for converting kernel arrival stamps."""
        self._rt_minus_mono_ns = time.time_ns() - time.monotonic_ns()

    @property
    def port(self) -> int:
        """The bound port (useful with port=0)."""
        return self.address[1]

    def set_peer(self, peer: tuple[str, int]) -> None:
        """Send to this address from now on (the flight computer knows the plant's address)."""
        host, port = peer
        self.peer = (socket.gethostbyname(host), int(port))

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
        self.peer = src
        return True

    def send(self, frame) -> bool:
        """Send one datagram to the peer without blocking; False (and counted) if not sent."""
        peer = self.peer
        if peer is None:
            self.send_no_peer += 1
            return False
        try:
            n = self._sock.sendto(frame, peer)
        except OSError:  # includes BlockingIOError (socket buffer full)
            self.send_errors += 1
            return False
        self.datagrams_out += 1
        self.bytes_out += n
        return True

    def send_to(self, frame, address: tuple[str, int]) -> bool:
        """Send one datagram to `address` instead of the peer (a second peer, e.g. the plant's standby
        lane on the same socket); counted like send()."""
        try:
            n = self._sock.sendto(frame, address)
        except OSError:
            self.send_errors += 1
            return False
        self.datagrams_out += 1
        self.bytes_out += n
        return True

    def recv_nowait(self) -> int:
        """Length of the next pending datagram (now in rx_buf), or -1 if none is pending."""
        sock = self._sock
        buf = self.rx_buf
        while True:
            try:
                if self._rx_ts:
                    n, anc, _flags, src = sock.recvmsg_into(self._bufs, 64)
                    if anc:
                        sec, nsec = _TIMESPEC.unpack(anc[0][2])
                        self.rx_mono_ns = sec * 1_000_000_000 + nsec - self._rt_minus_mono_ns
                    else:
                        self.rx_mono_ns = time.monotonic_ns()
                else:
                    n, src = sock.recvfrom_into(buf)
            except BlockingIOError:
                return -1
            except OSError:  # e.g. ECONNREFUSED reported from an earlier send
                self.recv_errors += 1
                continue
            if self.lock_peer and self.peer is not None and src != self.peer:
                self.foreign_in += 1
                continue
            self.last_source = src
            self.datagrams_in += 1
            self.bytes_in += n
            return n

    def drain(self, handle, budget: int = 0) -> int:
        """handle(n) for each datagram pending now, at most `budget` of them (0: all); returns how many."""
        done = 0
        while budget <= 0 or done < budget:
            n = self.recv_nowait()
            if n < 0:
                break
            handle(n)
            done += 1
        return done

    def recv_wait(self, timeout_s: float, spin_s: float = 0.0) -> int:
        """Like recv_nowait, but waits up to timeout_s [s] for a datagram; -1 on timeout.

        spin_s [s]: first poll without blocking for this long (lockstep: the answer usually comes
        within ~100 us, and a sleeping process wakes slowly on a VM), then block in poll().
        """
        n = self.recv_nowait()
        if n >= 0 or timeout_s <= 0.0:
            return n
        if spin_s > 0.0:
            spin_end = time.monotonic() + min(spin_s, timeout_s)
            while time.monotonic() < spin_end:
                n = self.recv_nowait()
                if n >= 0:
                    return n
        deadline = time.monotonic() + timeout_s
        while True:
            remaining_ms = (deadline - time.monotonic()) * 1000.0
            if remaining_ms <= 0.0:
                return -1
            self._poll.poll(remaining_ms)
            n = self.recv_nowait()
            if n >= 0:
                return n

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
