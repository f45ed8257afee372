"""Read a run's .tlog (8-byte big-endian timestamp [us since the Unix epoch] + one MAVLink frame per
record, fcs/icd/tlog_writer.py), summarise it, and turn HSV_SENSOR / HSV_ACTUATOR into columns.

The reader walks records by the frame length in each MAVLink header, so it needs no dialect to split
the file; a record that does not start with a MAVLink magic byte, or that runs past the end of the
file, is a corrupt or truncated tlog (TlogError with the byte offset). Message names, fields and units
come from the project's dialect (fcs.icd.dialect_loader).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

from fcs.icd.dialect_loader import load_dialect
from fcs.icd.signing import key_hash, signature

_TS = struct.Struct(">Q")
UNIT_SUFFIX = {"us": "us", "ns": "ns", "m": "m", "m/s": "mps", "rad": "rad", "rad/s": "radps"}
RENAME = {"time_usec": "sim_time_us", "valid": "valid_mask"}
EXPORT_MESSAGES = ("HSV_SENSOR", "HSV_ACTUATOR")


class TlogError(ValueError):
    """The tlog is missing, truncated or corrupt (message says where)."""


@dataclass
class Record:
    t_us: int
    offset: int
    frame: memoryview


def iter_records(data: bytes, allow_truncated: bool = False):
    """Records of a tlog's bytes; TlogError at the first bad one (or stop there if allow_truncated)."""
    pos, n = 0, len(data)
    mv = memoryview(data)
    while pos < n:
        if pos + 9 > n:
            if allow_truncated:
                return
            raise TlogError(f"truncated at byte {pos}: {n - pos} bytes left, a record needs at least 9")
        magic = data[pos + 8]
        if magic == 0xFD:
            if pos + 8 + 3 > n:
                length = n  # force the truncation error below
            else:
                length = 12 + data[pos + 9] + (13 if data[pos + 10] & 0x01 else 0)
        elif magic == 0xFE:
            length = 8 + data[pos + 9] if pos + 9 < n else n
        else:
            raise TlogError(f"corrupt at byte {pos}: record does not start with a MAVLink frame "
                            f"(byte 0x{magic:02x} after the timestamp)")
        end = pos + 8 + length
        if end > n:
            if allow_truncated:
                return
            raise TlogError(f"truncated at byte {pos}: the last record needs {end - pos} bytes, "
                            f"the file has {n - pos} left")
        yield Record(_TS.unpack_from(data, pos)[0], pos, mv[pos + 8:end])
        pos = end


def frame_header(frame) -> tuple[int, int, int, int, int, int]:
    """(msgid, sysid, compid, seq, payload offset, payload length) of a MAVLink 1 or 2 frame."""
    if frame[0] == 0xFD:
        return frame[7] | (frame[8] << 8) | (frame[9] << 16), frame[5], frame[6], frame[4], 10, frame[1]
    return frame[5], frame[3], frame[4], frame[2], 6, frame[1]


@dataclass
class TlogSummary:
    path: str
    records: int = 0
    first_t_us: int = 0
    last_t_us: int = 0
    by_type: dict = field(default_factory=dict)        # (name, sysid, compid) -> count
    streams: dict = field(default_factory=dict)        # (sysid, compid) -> {frames, lost}
    steps: dict = field(default_factory=dict)          # message name -> {unique, first, last, missing, repeats}
    signatures: dict | None = None                     # (sysid, compid) -> {signed, verified, bad}

    def span_s(self) -> float:
        return max(0.0, (self.last_t_us - self.first_t_us) / 1e6)


def summarise(path: Path, key: bytes | None = None, allow_truncated: bool = False) -> TlogSummary:
    """Counts by type and source, sequence gaps per stream, step gaps of HSV_*; signatures with `key`."""
    d = load_dialect()
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise TlogError(f"{path}: no such file") from None
    except OSError as exc:
        raise TlogError(f"{path}: {exc.strerror}") from None
    s = TlogSummary(str(path))
    last_seq: dict = {}
    step_sets: dict = {name: [] for name in EXPORT_MESSAGES}
    step_at = {}
    for name in EXPORT_MESSAGES:
        cls = getattr(d, f"MAVLink_{name.lower()}_message")
        step_at[cls.id] = (name, cls.unpacker, cls.ordered_fieldnames.index("step"))
    kh = key_hash(key) if key is not None else None
    if kh is not None:
        s.signatures = {}
    for rec in iter_records(data, allow_truncated):
        f = rec.frame
        msgid, sysid, compid, seq, at, plen = frame_header(f)
        if s.records == 0:
            s.first_t_us = rec.t_us
        s.records += 1
        s.last_t_us = rec.t_us
        cls = d.mavlink_map.get(msgid)
        name = cls.msgname if cls is not None else f"UNKNOWN_{msgid}"
        k = (name, sysid, compid)
        s.by_type[k] = s.by_type.get(k, 0) + 1
        st = s.streams.setdefault((sysid, compid), {"frames": 0, "lost": 0})
        st["frames"] += 1
        prev = last_seq.get((sysid, compid))
        if prev is not None:
            st["lost"] += (seq - prev - 1) % 256
        last_seq[(sysid, compid)] = seq
        if msgid in step_at:
            mname, unpacker, idx = step_at[msgid]
            raw = bytes(f[at:at + min(plen, unpacker.size)])
            step_sets[mname].append(unpacker.unpack(raw + bytes(unpacker.size - len(raw)))[idx])
        if kh is not None and f[0] == 0xFD:
            sig = s.signatures.setdefault((sysid, compid), {"signed": 0, "verified": 0, "bad": 0, "unsigned": 0})
            if f[2] & 0x01:
                sig["signed"] += 1
                ok = signature(kh, bytes(f[:len(f) - 6])) == bytes(f[len(f) - 6:])
                sig["verified" if ok else "bad"] += 1
            else:
                sig["unsigned"] += 1
    for name, steps in step_sets.items():
        if steps:
            u = set(steps)
            s.steps[name] = {"frames": len(steps), "unique": len(u), "first": min(u), "last": max(u),
                             "missing": max(u) - min(u) + 1 - len(u), "repeats": len(steps) - len(u)}
    return s


def column_names(cls) -> list[str]:
    """Export column names of a message class: field name plus its unit (from the dialect XML)."""
    out = []
    for f in cls.fieldnames:
        unit = cls.fieldunits_by_name.get(f, "")
        name = RENAME.get(f, f)
        suffix = UNIT_SUFFIX.get(unit, "")
        if suffix and not name.endswith("_" + suffix):
            name = f"{name}_{suffix}"
        out.append(name)
    return out


def columns(path: Path, message: str, allow_truncated: bool = False) -> dict[str, list]:
    """{column: values} of every `message` frame in the tlog, plus tlog time, source and sequence."""
    d = load_dialect()
    cls = getattr(d, f"MAVLink_{message.lower()}_message")
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise TlogError(f"{path}: {exc.strerror}") from None
    names = column_names(cls)
    order = [cls.ordered_fieldnames.index(f) for f in cls.fieldnames]
    cols: dict[str, list] = {"tlog_time_us": [], "sysid": [], "compid": [], "seq": []}
    for n in names:
        cols[n] = []
    size = cls.unpacker.size
    for rec in iter_records(data, allow_truncated):
        msgid, sysid, compid, seq, at, plen = frame_header(rec.frame)
        if msgid != cls.id:
            continue
        raw = bytes(rec.frame[at:at + min(plen, size)])
        vals = cls.unpacker.unpack(raw + bytes(size - len(raw)))
        cols["tlog_time_us"].append(rec.t_us)
        cols["sysid"].append(sysid)
        cols["compid"].append(compid)
        cols["seq"].append(seq)
        for n, i in zip(names, order):
            cols[n].append(vals[i])
    return cols
