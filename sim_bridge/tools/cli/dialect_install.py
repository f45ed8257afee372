"""Make the project's MAVLink dialect (and the vehicle's mode names) available to stock pymavlink tools.

Stock tools (`mavlogdump.py --dialect=hsv`, `mavgraph.py`, `mavloss.py`, `mavutil.mavlink_connection(
path, dialect="hsv")`, MAVProxy) import a dialect as `pymavlink.dialects.v20.<name>` (or `.v10.`
before they see a MAVLink 2 frame), and generate it on first use only from an XML in that same
folder, which must also hold the XMLs it includes (common.xml: pymavlink ships it there). So
`install()` copies fcs/icd/dialect/hsv.xml into pymavlink's `dialects/v20/` and `dialects/v10/`
of the running Python environment and generates `hsv.py` beside each with pymavlink's own mavgen
(so a tool never needs write access later). The first line of each generated file records the
dialect hash (fcs.icd.dialect_loader.dialect_hash: the XML, its includes and the pymavlink
version), so a second install does nothing and a changed hsv.xml or pymavlink is regenerated.

Mode names: pymavlink reads `~/.pymavlink/custom_mode_map.json` ({MAV_TYPE: {custom_mode: name}})
when it is imported; `install()` merges the entry of sim_bridge/app/gcs/status.py (MAV_TYPE_GENERIC)
into that file, keeping every other entry, and refuses to replace a different entry for that type
unless forced.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from pathlib import Path

from fcs.icd.dialect_loader import DIALECT_NAME, DIALECT_XML, dialect_hash
from fcs.runtime.process.files import UnsafeFileError, write_atomic
from sim_bridge.app.gcs.status import mode_map_entry

STAMP_PREFIX = "# hsv-hil dialect "
VERSIONS = (("v20", "2.0"), ("v10", "1.0"))


class DialectInstallError(RuntimeError):
    """The dialect or the mode names could not be installed (message says why and what to do)."""


def pymavlink_dialects_dir() -> Path:
    import pymavlink
    return Path(pymavlink.__file__).resolve().parent / "dialects"


def default_mode_map_path() -> Path:
    return Path(os.path.expanduser(os.path.join("~", ".pymavlink", "custom_mode_map.json")))


def _stamp() -> str:
    return f"{STAMP_PREFIX}{dialect_hash(DIALECT_XML)}\n"


def _installed_stamp(py: Path) -> str:
    try:
        with open(py, encoding="utf-8") as fh:
            return fh.readline()
    except OSError:
        return ""


def _atomic_write(path: Path, data: bytes) -> None:
    """`data` at `path`, mode 0644 (pymavlink's files and the mode map are read by every user)."""
    write_atomic(path, data, 0o644)


def _generate(xml: Path, py: Path, wire: str) -> None:
    from pymavlink.generator import mavgen, mavparse
    proto = mavparse.PROTOCOL_2_0 if wire == "2.0" else mavparse.PROTOCOL_1_0
    work = Path(tempfile.mkdtemp(dir=py.parent, prefix=".hsv-gen-"))
    try:
        out = work / py.name
        captured = io.StringIO()
        with contextlib.redirect_stdout(captured), contextlib.redirect_stderr(captured):
            try:
                ok = mavgen.mavgen(mavgen.Opts(str(out), wire_protocol=proto, language="Python3", validate=True),
                                   [str(xml)])
            except SystemExit as exc:
                ok = exc.code == 0
        if not ok or not out.is_file():
            raise DialectInstallError(f"mavgen failed on {xml}:\n{captured.getvalue()[-2000:]}")
        _atomic_write(py, _stamp().encode() + out.read_bytes())
    finally:
        for f in work.iterdir():
            f.unlink()
        work.rmdir()


def status(mode_map: Path | None = None) -> dict:
    """What is installed: per wire version xml/py present and current; the mode-name entry."""
    root = pymavlink_dialects_dir()
    ours = DIALECT_XML.read_bytes()
    out = {"pymavlink_dialects": str(root), "versions": {}}
    for v, _wire in VERSIONS:
        xml, py = root / v / f"{DIALECT_NAME}.xml", root / v / f"{DIALECT_NAME}.py"
        out["versions"][v] = {"xml": str(xml), "xml_current": xml.is_file() and xml.read_bytes() == ours,
                              "py": str(py), "py_current": _installed_stamp(py) == _stamp()}
    path = mode_map or default_mode_map_path()
    entry = mode_map_entry()
    try:
        current = json.loads(path.read_text()) if path.is_file() else {}
    except (OSError, ValueError):
        current = None
    out["mode_map"] = {"path": str(path), "current": isinstance(current, dict) and
                       all(current.get(k) == v for k, v in entry.items())}
    out["ok"] = all(x["xml_current"] and x["py_current"] for x in out["versions"].values())
    return out


def install(mode_names: bool = True, mode_map: Path | None = None, force: bool = False) -> list[str]:
    """Install the dialect (idempotent); returns one line per action taken or found done."""
    root = pymavlink_dialects_dir()
    ours = DIALECT_XML.read_bytes()
    said = []
    for v, wire in VERSIONS:
        folder = root / v
        if not (folder / "common.xml").is_file():
            raise DialectInstallError(f"{folder} has no common.xml (hsv.xml includes it); is this a complete "
                                      f"pymavlink installation?")
        xml, py = folder / f"{DIALECT_NAME}.xml", folder / f"{DIALECT_NAME}.py"
        try:
            if not (xml.is_file() and xml.read_bytes() == ours):
                _atomic_write(xml, ours)
                said.append(f"copied {DIALECT_XML} -> {xml}")
            else:
                said.append(f"{xml}: already current")
            if _installed_stamp(py) != _stamp():
                _generate(xml, py, wire)
                said.append(f"generated {py} (MAVLink {wire}, mavgen of pymavlink)")
            else:
                said.append(f"{py}: already current")
        except (PermissionError, UnsafeFileError) as exc:
            why = exc.strerror if isinstance(exc, PermissionError) else exc
            raise DialectInstallError(f"cannot write into {folder} ({why}): install into a virtual "
                                      f"environment you own (e.g. this project's .venv)") from None
    if mode_names:
        said.append(_install_mode_map(mode_map or default_mode_map_path(), force))
    return said


def _install_mode_map(path: Path, force: bool) -> str:
    entry = mode_map_entry()
    current = {}
    if path.is_file():
        try:
            current = json.loads(path.read_text())
        except ValueError as exc:
            raise DialectInstallError(f"{path} is not valid JSON ({exc}); pymavlink would refuse it too. "
                                      f"Fix or remove it, or pass --no-mode-names") from None
        if not isinstance(current, dict):
            raise DialectInstallError(f"{path} does not hold a JSON object")
    for k, v in entry.items():
        if k in current and current[k] != v and not force:
            raise DialectInstallError(f"{path} already names the modes of MAV_TYPE {k} differently "
                                      f"({current[k]}); pass --force to replace that entry or --no-mode-names")
    if all(current.get(k) == v for k, v in entry.items()):
        return f"{path}: mode names already present"
    current.update(entry)
    path.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write(path, (json.dumps(current, indent=2, sort_keys=True) + "\n").encode())
    return f"wrote mode names {entry} into {path}"


def uninstall(mode_map: Path | None = None) -> list[str]:
    """Remove what install() put in place (only files that are ours); returns what was done."""
    root = pymavlink_dialects_dir()
    said = []
    for v, _wire in VERSIONS:
        for name in (f"{DIALECT_NAME}.xml", f"{DIALECT_NAME}.py"):
            f = root / v / name
            if not f.is_file():
                continue
            if name.endswith(".xml") and f.read_bytes() != DIALECT_XML.read_bytes():
                said.append(f"{f}: not ours, kept")
                continue
            f.unlink()
            said.append(f"removed {f}")
    path = mode_map or default_mode_map_path()
    if path.is_file():
        try:
            current = json.loads(path.read_text())
        except ValueError:
            return said + [f"{path}: not valid JSON, left alone"]
        entry = mode_map_entry()
        if isinstance(current, dict) and any(current.get(k) == v for k, v in entry.items()):
            for k, v in entry.items():
                if current.get(k) == v:
                    del current[k]
            _atomic_write(path, (json.dumps(current, indent=2, sort_keys=True) + "\n").encode())
            said.append(f"removed the mode names from {path}")
    return said
