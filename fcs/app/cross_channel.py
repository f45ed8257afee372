"""The cross-channel data link (CCDL) of a redundant pair: the active lane's law state, to the standby.

Why a link of its own: a real dual-lane flight computer has a dedicated cross-channel link between
its lanes, independent of the sensor and actuator buses; here it is one UDP socket per lane on
127.0.0.1, lane to lane, so a fault on a lane's plant link (the fault proxy on the primary's path)
does not take the state away from the standby. Why MAVLink chunks: the state is 1.5-2.5 kB
(`FlightComputer.state()` of the SMO or UKF configurations: networks, filters, observer, PI
integrator, command filters, cycle bookkeeping), a MAVLink payload at most 255 bytes; every chunk is
an HSV_XCH_STATE frame signed with the run's key (per-stream replay protection, link id 1), so a
forged or replayed state is refused like a forged command, and stock tools can read the traffic.

`StateLayout` turns a state dict into float64 bytes and back in a layout both lanes derive from their
own (identical) configuration; its CRC-32 travels in every chunk, and a snapshot of another layout
is refused (counted). `CrossChannelLink` sends a snapshot as n chunks in one go (about 10 frames,
direct struct packing into the signing buffer) and assembles what it receives; the newest complete
snapshot wins. The peer's address is given (`peer_port`) or learned from its first authentic frame
and followed when it changes (a restarted lane on a new port), as the plant does.
"""
from __future__ import annotations

import struct
import zlib

import numpy as np

from fcs.icd import reasons as R
from fcs.icd.codec import FCS_COMPONENT_ID, LANE_SYSTEM_IDS
from fcs.icd.endpoint import UdpEndpoint
from fcs.icd.frame_verifier import FrameVerifier
from fcs.icd.mavlink_frame import MAX_PAYLOAD_LEN, PAYLOAD_OFFSET, FrameEncoder
from fcs.icd.standard import heartbeat

CCDL_LINK_ID = 1            # the lanes' link ids: 0 to the plant, 1 to each other
_HEAD = struct.Struct("<IIHHBB")    # step, layout, snapshot, total_len, chunk, n_chunks (then data)


class LayoutError(ValueError):
    """A state that does not fit the layout (another configuration)."""


def _flatten(d: dict, prefix: str, out: list) -> None:
    for k, v in d.items():
        if isinstance(v, dict):
            _flatten(v, f"{prefix}{k}/", out)
        else:
            out.append((f"{prefix}{k}", np.asarray(v, dtype=np.float64)))


def _tree(d: dict, flat: np.ndarray, off: int):
    """[(key, sub-tree (a list) or leaf (start, shape, size)) per entry, in the dict's order], the next offset."""
    out = []
    for k, v in d.items():
        if isinstance(v, dict):
            sub, off = _tree(v, flat, off)
            out.append((k, sub))
        else:
            a = np.asarray(v, dtype=np.float64)
            out.append((k, (off, a.shape, a.size)))
            off += a.size
    return out, off


def _fill(tree: list, d: dict, flat: np.ndarray) -> None:
    """The leaves of d into flat as the tree says; a missing, extra or reshaped leaf raises."""
    if len(d) != len(tree):
        raise KeyError(f"{len(d)} entries where the layout has {len(tree)}")
    for k, spec in tree:
        v = d[k]
        if type(spec) is list:                  # a sub-tree
            if not isinstance(v, dict):
                raise TypeError(f"{k}: not a table")
            _fill(spec, v, flat)
            continue
        off, shape, size = spec
        if isinstance(v, dict):
            raise TypeError(f"{k}: a table where the layout has a value")
        if size == 1 and not shape:
            flat[off] = v
        else:
            a = np.asarray(v, dtype=np.float64)
            if a.shape != shape:
                raise ValueError(f"{k}: shape {a.shape}, the layout has {shape}")
            flat[off:off + size] = a.reshape(-1)


class StateLayout:
    """Names and shapes of a state dict's leaves, in order; pack() -> float64 bytes, unpack() -> dict."""

    def __init__(self, template: dict) -> None:
        leaves: list = []
        _flatten(template, "", leaves)
        self.entries = tuple((name, v.shape) for name, v in leaves)
        self.sizes = tuple(int(v.size) for _, v in leaves)
        self.n_bytes = 8 * sum(self.sizes)
        self.crc = zlib.crc32(repr(self.entries).encode())
        self._flat = np.zeros(self.n_bytes // 8)
        self._tree = _tree(template, self._flat, 0)[0]    # the dict's shape, each leaf's slot in _flat

    def pack(self, state: dict) -> bytes:
        """The state's leaves as float64 bytes, in the layout's order (LayoutError if it has another)."""
        try:
            _fill(self._tree, state, self._flat)
        except (KeyError, TypeError, ValueError) as exc:
            raise LayoutError(f"the state does not have the layout of this configuration ({exc})") from None
        return self._flat.tobytes()

    def unpack(self, data: bytes) -> dict:
        if len(data) != self.n_bytes:
            raise LayoutError(f"{len(data)} bytes, the layout has {self.n_bytes}")
        flat = np.frombuffer(data, dtype=np.float64)
        root: dict = {}
        off = 0
        for (name, shape), size in zip(self.entries, self.sizes):
            v = flat[off:off + size].reshape(shape).copy()
            off += size
            node = root
            parts = name.split("/")
            for p in parts[:-1]:
                node = node.setdefault(p, {})
            node[parts[-1]] = v if v.ndim else float(v)
        return root


class CrossChannelLink:
    """One lane's end of the CCDL: sends snapshots as the lane `lane` (0 A, 1 B), receives the other's."""

    def __init__(self, key: bytes, lane: int, clock, dialect, bind: tuple[str, int] = ("127.0.0.1", 0),
                 peer: tuple[str, int] | None = None) -> None:
        cls = dialect.MAVLink_hsv_xch_state_message
        if tuple(cls.ordered_fieldnames) != ("step", "layout", "snapshot", "total_len", "chunk", "n_chunks", "data"):
            raise ValueError("HSV_XCH_STATE in the dialect does not match the cross-channel codec")
        self.d = dialect
        self.lane = lane
        self._msgid, self._crc_extra, self._full = cls.id, cls.crc_extra, cls.unpacker.size
        self.chunk_len = self._full - _HEAD.size
        self.frame = FrameEncoder(key, LANE_SYSTEM_IDS[lane], FCS_COMPONENT_ID, CCDL_LINK_ID, clock)
        self._hb_mav = dialect.MAVLink(None, srcSystem=LANE_SYSTEM_IDS[lane], srcComponent=FCS_COMPONENT_ID)
        self.verifier = FrameVerifier(dialect, key, LANE_SYSTEM_IDS[1 - lane], FCS_COMPONENT_ID, clock)
        self.ep = UdpEndpoint(bind[1], host=bind[0], peer=peer, what="fcs --cross-channel-bind")
        self.counts = np.zeros(R.N_REASONS, dtype=np.uint64)
        self._pad = bytearray(MAX_PAYLOAD_LEN)
        self._snapshot_out = 0
        self.snapshots_sent = 0
        self.frames_sent = 0
        self.snapshots_received = 0
        self.chunks_out_of_order = 0
        self._asm: bytearray | None = None
        self._asm_key = None          # (snapshot, step, layout, total_len, n_chunks) being assembled
        self._asm_got = 0

    @property
    def port(self) -> int:
        return self.ep.port

    # -- sending -----------------------------------------------------------------------------------
    def hello(self) -> None:
        """A signed HEARTBEAT: the other lane learns (or follows) our address from it."""
        msg = heartbeat(self.d)
        unsigned = msg.pack(self._hb_mav)
        plen = unsigned[1]
        self.frame.buf[PAYLOAD_OFFSET:PAYLOAD_OFFSET + plen] = unsigned[PAYLOAD_OFFSET:PAYLOAD_OFFSET + plen]
        self.ep.send(self.frame.finish(msg.id, msg.crc_extra, plen))

    def send_state(self, step: int, layout_crc: int, data: bytes) -> int:
        """The snapshot `data` taken after `step`, as n chunks; returns the frames sent."""
        n = -(-len(data) // self.chunk_len)
        if n > 255 or len(data) > 0xFFFF:
            raise ValueError(f"a state of {len(data)} bytes does not fit one snapshot")
        snap = self._snapshot_out = (self._snapshot_out + 1) & 0xFFFF
        buf, cl, sent = self.frame.buf, self.chunk_len, 0
        start = PAYLOAD_OFFSET + _HEAD.size
        for i in range(n):
            part = data[i * cl:(i + 1) * cl]
            _HEAD.pack_into(buf, PAYLOAD_OFFSET, step, layout_crc, snap, len(data), i, n)
            buf[start:start + len(part)] = part
            if len(part) < cl:
                buf[start + len(part):start + cl] = bytes(cl - len(part))
            if self.ep.send(self.frame.finish(self._msgid, self._crc_extra, self._full)):
                sent += 1
        self.snapshots_sent += 1
        self.frames_sent += sent
        return sent

    # -- receiving ---------------------------------------------------------------------------------
    def poll(self):
        """Handle what is pending; (step, layout_crc, data) of the newest snapshot completed, else None."""
        done = None
        while True:
            n = self.ep.recv_nowait()
            if n < 0:
                return done
            snap = self._handle(n)
            if snap is not None:
                done = snap

    def _handle(self, n: int):
        v = self.verifier
        buf = self.ep.rx_buf
        r = v.verify(buf, n)
        if r == R.ACCEPTED and v.msgid != self._msgid:
            r = R.OTHER
        elif r == R.ACCEPTED and v.payload_len > self._full:
            r = R.BAD_LENGTH
        self.counts[r] += 1
        if not R.is_authentic(r):
            return None
        self.ep.adopt_source()      # the other lane (a restarted one: its new port)
        if r != R.ACCEPTED:
            return None
        pad = self._pad
        plen = v.payload_len
        pad[0:self._full] = bytes(self._full)
        pad[0:plen] = buf[PAYLOAD_OFFSET:PAYLOAD_OFFSET + plen]
        step, layout, snap, total, chunk, n_chunks = _HEAD.unpack_from(pad, 0)
        key = (snap, step, layout, total, n_chunks)
        if key != self._asm_key:
            if self._asm_key is not None and self._asm_got:
                self.chunks_out_of_order += 1    # the previous snapshot stays incomplete: dropped
            self._asm_key, self._asm, self._asm_got = key, bytearray(n_chunks * self.chunk_len), 0
        if chunk >= n_chunks or self._asm_got & (1 << chunk):
            return None
        cl = self.chunk_len
        self._asm[chunk * cl:(chunk + 1) * cl] = pad[_HEAD.size:_HEAD.size + cl]
        self._asm_got |= 1 << chunk
        if self._asm_got != (1 << n_chunks) - 1:
            return None
        self.snapshots_received += 1
        data = bytes(self._asm[:total])
        self._asm_key, self._asm, self._asm_got = None, None, 0
        return step, layout, data

    def summary(self) -> dict:
        return {"port": self.ep.port, "peer": list(self.ep.peer) if self.ep.peer else None,
                "peer_changes": self.ep.peer_changes, "snapshots_sent": self.snapshots_sent,
                "frames_sent": self.frames_sent, "snapshots_received": self.snapshots_received,
                "incomplete_snapshots": self.chunks_out_of_order,
                "rejects": {k: c for k, c in R.counts_by_name(self.counts).items() if c and k not in ("accepted", "other")}}

    def close(self) -> None:
        self.ep.close()
