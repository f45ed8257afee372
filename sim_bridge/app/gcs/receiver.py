"""The ground-station port's receiving side: its own socket (fcs.icd.endpoint.UdpEndpoint), read with
the endpoint's budgeted `drain` like the HIL link's sockets, and a count of every datagram.

Bounded: at most `rx_per_step` datagrams per call and `rx_per_s` per second (a token bucket, burst
max(rx_per_step, rx_per_s / 10)); the rest waits in the kernel (a 64 KiB receive buffer, RCVBUF_BYTES),
whose drops the endpoint reads with SO_RXQ_OVFL and, at the end, from /proc/net/udp. At finish()
what is still queued is read and counted (not answered). So every datagram that reached the socket is
in the summary: by kind (reject reason or message type) or as a kernel drop. Checked frames go to the
port's .tlog and, if they are to be answered, to `on_frame(reader, buf, src)`.
"""
from __future__ import annotations

from fcs.icd.endpoint import UdpEndpoint
from sim_bridge.app.gcs.frames import OK, REJECT_NAMES, GcsFrameReader

RCVBUF_BYTES = 64 * 1024


class GcsReceiver:
    def __init__(self, dialect, signing: str, key: bytes | None, clock, bind_port: int, peer: tuple[str, int],
                 rx_per_step: int, rx_per_s: int, tlog, on_frame) -> None:
        self.ep = UdpEndpoint(int(bind_port), peer=peer, rcvbuf_bytes=RCVBUF_BYTES, what="ground-station port")
        self.reader = GcsFrameReader(dialect, signing, key, clock)
        self.tlog = tlog
        self.on_frame = on_frame
        self.rx_per_step = int(rx_per_step)
        self.rx_per_s = int(rx_per_s)
        self.burst = max(self.rx_per_step, self.rx_per_s // 10)
        self._tokens = float(self.burst)
        self._t_tokens = -1
        self.by_kind: dict[str, int] = {}
        self.rejected = 0
        self.read_at_end = 0
        self.budget_deferrals = 0

    @property
    def datagrams(self) -> int:
        return self.ep.datagrams_in

    def receive(self, now_ns: int) -> None:
        """Read and handle what the budgets allow now (one call per plant step): the endpoint's
        budgeted drain, its budget the smaller of rx_per_step and the tokens left."""
        if self._t_tokens < 0:
            self._t_tokens = now_ns
        self._tokens = min(self.burst, self._tokens + (now_ns - self._t_tokens) * self.rx_per_s * 1e-9)
        self._t_tokens = now_ns
        budget = min(self.rx_per_step, int(self._tokens))
        if budget < 1:
            if self.ep.pending():
                self.budget_deferrals += 1
            return
        self._tokens -= self.ep.drain(self._answer, budget)

    def read_rest(self) -> None:
        """End of the run: read and count (without answering) what is still queued (bounded: the
        kernel holds at most RCVBUF_BYTES of datagrams); then the exact kernel drop count."""
        self.read_at_end += self.ep.drain(self._count_only, 1_000_000)
        self.ep.read_kernel_drops()

    def _answer(self, n: int) -> None:
        self._handle(n, self.ep.last_source, answer=True)

    def _count_only(self, n: int) -> None:
        self._handle(n, self.ep.last_source, answer=False)

    def _handle(self, n: int, src, answer: bool) -> None:
        buf = self.ep.rx_buf
        r = self.reader.check(buf, n)
        if r != OK:
            self.rejected += 1
            self._count(REJECT_NAMES[r])
            return
        self._count(self.reader.cls.msgname)
        if self.tlog is not None:
            self.tlog.append(memoryview(buf)[:n])
        if answer:
            self.on_frame(self.reader, buf, src)

    def _count(self, kind: str) -> None:
        self.by_kind[kind] = self.by_kind.get(kind, 0) + 1

    def summary(self, not_for_us: int) -> dict:
        ep = self.ep
        return {"datagrams": ep.datagrams_in, "by_kind": dict(sorted(self.by_kind.items())),
                "rejected": self.rejected, "not_for_us": not_for_us, "read_at_end_unanswered": self.read_at_end,
                "kernel_dropped": ep.kernel_drops, "rcvbuf_bytes": ep.rcvbuf_bytes,
                "budget_deferrals": self.budget_deferrals, "budget_exhausted": ep.budget_exhausted,
                "recv_errors": ep.recv_errors,
                "budget_per_step": self.rx_per_step, "budget_per_s": self.rx_per_s,
                "sources": ep.summary()["sources"]}
