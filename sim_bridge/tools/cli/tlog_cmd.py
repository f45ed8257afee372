"""`hsv tlog RUN_DIR`: what a run's traffic.tlog holds, and HSV_SENSOR / HSV_ACTUATOR for pandas.

Prints messages by type and source (system:component) with their rates, frames lost per stream
(MAVLink sequence gaps, as mavloss.py counts them), step gaps and repeats of HSV_SENSOR and
HSV_ACTUATOR, the signatures checked with the run's link.key (when the folder has it), and the
rejected datagrams from the run's plant_summary.json / fcs_summary.json. `--export csv|parquet`
writes hsv_sensor.<ext> and hsv_actuator.<ext> (units in the column names, e.g. airspeed_mps).
Exit codes: 0 done, 2 bad input (no such folder or file, truncated or corrupt tlog).
"""
from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

HELP = ("Summarise a run's traffic.tlog (messages by type and source, rates, sequence and step gaps, "
        "signatures, rejected counts) and export HSV_SENSOR / HSV_ACTUATOR to CSV or Parquet.")
EXIT_OK, EXIT_BAD_INPUT = 0, 2


def add_arguments(p) -> None:
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder (logs/<run>) or a .tlog file")
    p.add_argument("--file", default="traffic.tlog",
                   help="tlog inside RUN_DIR (default traffic.tlog; gcs.tlog is the ground-station port's)")
    p.add_argument("--export", choices=("csv", "parquet"),
                   help="also write hsv_sensor.<ext> and hsv_actuator.<ext> (one row per frame)")
    p.add_argument("--out", help="folder for the exported files (default: RUN_DIR)")
    p.add_argument("--allow-truncated", action="store_true",
                   help="summarise up to a truncated last record instead of refusing the file")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _key(run_dir: Path) -> bytes | None:
    from fcs.icd.key_file import KeyFileError, load_key_file
    try:
        return load_key_file(run_dir / "link.key") if (run_dir / "link.key").exists() else None
    except KeyFileError:
        return None


def _rejects(run_dir: Path) -> dict:
    plant, fcs = _read_json(run_dir / "plant_summary.json"), _read_json(run_dir / "fcs_summary.json")
    out = {}
    if plant:
        out["plant"] = {k: v for k, v in (plant.get("rejects") or {}).items() if k not in ("accepted", "other")}
        gcs = plant.get("gcs") or {}
        if gcs:
            rx = gcs.get("rx", {})
            out["ground_station_port"] = {"rejected": rx.get("rejected"), "kernel_dropped": rx.get("kernel_dropped"),
                                          "param_sets_refused": gcs.get("param_sets_refused"),
                                          "commands": gcs.get("commands")}
    if fcs:
        out["fcs"] = {k: v for k, v in (fcs.get("link_rejects") or {}).items() if k not in ("accepted", "other")}
    return out


def _export(tlog: Path, fmt: str, out_dir: Path, allow_truncated: bool) -> list[Path]:
    """hsv_sensor.<fmt> and hsv_actuator.<fmt> into out_dir (an existing folder keeps its other files;
    each export replaces its own file atomically, never through a symbolic link)."""
    from fcs.runtime.process.files import write_atomic
    from sim_bridge.tools.cli.tlog_reader import EXPORT_MESSAGES, TlogError, columns
    if out_dir.exists() and not out_dir.is_dir() or out_dir.is_symlink():
        raise TlogError(f"--out {out_dir} is not a folder" + (" (a symbolic link)" if out_dir.is_symlink() else ""))
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name in EXPORT_MESSAGES:
        cols = columns(tlog, name, allow_truncated)
        path = out_dir / f"{name.lower()}.{fmt}"
        if path.is_symlink() or path.exists() and not path.is_file():
            raise TlogError(f"{path} exists and is not a regular file: not replaced")
        buf = io.BytesIO()
        if fmt == "csv":
            text = io.TextIOWrapper(buf, newline="", encoding="utf-8", write_through=True)
            w = csv.writer(text)
            w.writerow(cols.keys())
            w.writerows(zip(*cols.values()))
            text.detach()
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq
            pq.write_table(pa.table(cols), buf)
        write_atomic(path, buf.getvalue())
        written.append(path)
    return written


def main(args) -> int:
    from sim_bridge.tools.cli.tlog_reader import TlogError, summarise
    target = Path(args.run_dir)
    if target.is_dir():
        run_dir, tlog = target, target / args.file
    elif target.is_file():
        run_dir, tlog = target.parent, target
    else:
        print(f"hsv: error: {target}: no such run folder or file", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        s = summarise(tlog, _key(run_dir), args.allow_truncated)
        if s.records == 0:
            raise TlogError(f"{tlog}: empty (no records)")
        written = _export(tlog, args.export, Path(args.out) if args.out else run_dir,
                          args.allow_truncated) if args.export else []
    except TlogError as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    rejects = _rejects(run_dir)
    if args.json:
        print(json.dumps({"file": s.path, "records": s.records, "span_s": s.span_s(),
                          "by_type": [{"type": k[0], "sysid": k[1], "compid": k[2], "count": v,
                                       "rate_hz": round(v / s.span_s(), 2) if s.span_s() else None}
                                      for k, v in sorted(s.by_type.items())],
                          "streams": {f"{a}:{b}": v for (a, b), v in sorted(s.streams.items())},
                          "steps": s.steps,
                          "signatures": {f"{a}:{b}": v for (a, b), v in sorted((s.signatures or {}).items())},
                          "rejects": rejects, "exported": [str(p) for p in written]}, indent=2))
        return EXIT_OK
    print(_format(s, rejects, written))
    return EXIT_OK


def _format(s, rejects: dict, written: list) -> str:
    span = s.span_s()
    lines = [f"{s.path}: {s.records} frames over {span:.3f} s"]
    lines.append(f"  {'message':<22} {'source':>7} {'count':>9} {'rate [Hz]':>10}")
    for (name, sysid, compid), n in sorted(s.by_type.items(), key=lambda kv: (-kv[1], kv[0])):
        rate = f"{n / span:10.1f}" if span else f"{'-':>10}"
        lines.append(f"  {name:<22} {f'{sysid}:{compid}':>7} {n:9d} {rate}")
    lines.append("  streams (MAVLink sequence numbers)")
    for (sysid, compid), st in sorted(s.streams.items()):
        loss = 100.0 * st["lost"] / (st["frames"] + st["lost"]) if st["frames"] else 0.0
        lines.append(f"    {sysid}:{compid}  frames {st['frames']}  lost {st['lost']} ({loss:.2f} %)")
    for name, st in s.steps.items():
        lines.append(f"  {name} steps {st['first']}..{st['last']}: {st['unique']} distinct, missing {st['missing']}, "
                     f"repeated frames {st['repeats']}")
    if s.signatures is not None:
        for (sysid, compid), sig in sorted(s.signatures.items()):
            lines.append(f"  signatures {sysid}:{compid} with link.key: {sig['verified']} verified, {sig['bad']} bad, "
                         f"{sig['unsigned']} unsigned")
    else:
        lines.append("  signatures: not checked (no readable link.key beside the tlog)")
    for side, r in rejects.items():
        lines.append(f"  rejected ({side}): {r}")
    for p in written:
        lines.append(f"  exported {p}")
    return "\n".join(lines)
