"""The project dialect: generation with mavgen, cache key, atomic publish, id collisions."""
from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from fcs.icd import dialect_loader as DL

HSV_MESSAGES = {"HSV_SENSOR": 51900, "HSV_ACTUATOR": 51901, "HSV_LINK_STATUS": 51902, "HSV_LANE_STATUS": 51903,
                "HSV_XCH_STATE": 51904}
SI_UNIT_WORDS = ("us", "ns", "m/s", "m", "rad", "rad/s", "dimensionless", "fraction")


def test_load_dialect_has_project_messages_as_mavlink2():
    d = DL.load_dialect()
    assert d.WIRE_PROTOCOL_VERSION == "2.0"
    for name, msgid in HSV_MESSAGES.items():
        assert getattr(d, f"MAVLINK_MSG_ID_{name}") == msgid
        assert d.mavlink_map[msgid].msgname == name
    assert d.MAVLINK_MSG_ID_HEARTBEAT == 0  # common.xml was included
    assert DL.load_dialect() is d  # imported once per process
    path = Path(d.__file__)
    assert path.name == f"hsv_{DL.dialect_hash()[:16]}.py"


def test_message_ids_and_names_collide_with_nothing_in_pymavlink_all_xml():
    from pymavlink.dialects.v20 import all as all_dialect
    all_names = {cls.msgname for cls in all_dialect.mavlink_map.values()}
    for name, msgid in HSV_MESSAGES.items():
        assert msgid not in all_dialect.mavlink_map, f"{name} id {msgid} is taken in all.xml"
        assert name not in all_names
    # and our dialect still carries every common message unchanged
    d = DL.load_dialect()
    from pymavlink.dialects.v20 import common
    for msgid, cls in common.mavlink_map.items():
        assert d.mavlink_map[msgid].crc_extra == cls.crc_extra


def test_every_field_description_states_an_si_unit():
    root = ET.parse(DL.DIALECT_XML).getroot()
    fields = root.findall("./messages/message/field")
    assert len(fields) == 13 + 7 + 6 + 6 + 7
    for f in fields:
        text = (f.text or "").rstrip(". ")
        last = text.rsplit(",", 1)[-1].strip().split()
        assert last and any(w in SI_UNIT_WORDS for w in last), f"{f.get('name')}: {f.text!r}"
    physical = {f.get("name"): f.get("type") for f in fields if f.get("units") in ("m", "m/s", "rad", "rad/s")}
    assert physical.pop("altitude") == "double"  # float64: see fcs/icd/wire_units.py
    assert set(physical.values()) == {"float"}


def _copy_xml(tmp_path: Path, extra_comment: str = "") -> Path:
    src = DL.DIALECT_XML.read_text(encoding="utf-8")
    dst = tmp_path / "xml" / "hsv.xml"
    dst.parent.mkdir(exist_ok=True)
    dst.write_text(src.replace("<messages>", f"<messages>{extra_comment}", 1), encoding="utf-8")
    return dst


def test_regenerates_only_when_the_content_hash_changes(tmp_path):
    xml = _copy_xml(tmp_path)
    out = tmp_path / "out"
    first = DL.generate_dialect(xml, out)
    mtime = first.stat().st_mtime_ns
    assert DL.generate_dialect(xml, out) == first
    assert first.stat().st_mtime_ns == mtime  # not regenerated
    xml.write_text(xml.read_text().replace("about 1 Hz", "about 2 Hz"), encoding="utf-8")
    second = DL.generate_dialect(xml, out)
    assert second != first and second.is_file()
    assert "about 2 Hz" in second.read_text(encoding="utf-8")
    assert not [p for p in out.iterdir() if p.name.startswith(".gen-")]  # temp dirs cleaned


@pytest.mark.process
def test_two_processes_generating_at_the_same_moment(tmp_path):
    xml = _copy_xml(tmp_path, "<!-- race -->")
    out = tmp_path / "out"
    go = tmp_path / "go"
    code = (
        "import os, sys, time\n"
        "from pathlib import Path\n"
        "from fcs.icd import dialect_loader as DL\n"
        f"while not os.path.exists({str(go)!r}): time.sleep(0.001)\n"
        f"mod = DL.load_dialect(Path({str(xml)!r}), Path({str(out)!r}))\n"
        "print(mod.__file__, mod.MAVLINK_MSG_ID_HSV_SENSOR)\n"
    )
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    go.write_text("")
    results = [p.communicate(timeout=120) for p in procs]
    for p, (stdout, stderr) in zip(procs, results):
        assert p.returncode == 0, stderr
    files = {r[0].split()[0] for r in results}
    assert len(files) == 1 and all(r[0].split()[1] == "51900" for r in results)
    module = Path(files.pop())
    names = sorted(p.name for p in out.iterdir())
    # one module, and beside it at most its compiled-code cache; no temporary file of either process left
    assert names in ([module.name], sorted([module.name, f"{module.stem}.{sys.implementation.cache_tag}.code"]))


def test_falls_back_to_user_cache_when_package_dir_unwritable(tmp_path, monkeypatch):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("a file where a directory should be")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    xml = _copy_xml(tmp_path, "<!-- cache -->")
    path = DL.generate_dialect(xml, blocker / "generated")
    assert path.parent == tmp_path / "cache" / "hsv-hil" / "dialects"


def test_missing_include_is_a_clear_error(tmp_path):
    xml = tmp_path / "bad.xml"
    xml.write_text("<mavlink><include>no_such_dialect.xml</include><messages/></mavlink>")
    with pytest.raises(DL.DialectError, match="no_such_dialect.xml"):
        DL.generate_dialect(xml, tmp_path / "out")


def test_invalid_xml_is_a_clear_error_not_an_exit(tmp_path):
    xml = tmp_path / "broken.xml"
    xml.write_text('<mavlink><messages><message id="51999" name="X">'
                   '<field type="float" name="a">no description element</field>'
                   '</message></messages>')  # unclosed <mavlink>
    with pytest.raises(DL.DialectError):
        DL.generate_dialect(xml, tmp_path / "out")


@pytest.mark.process
def test_fresh_process_sets_mavlink20_before_pymavlink_loads():
    env = {k: v for k, v in os.environ.items() if k != "MAVLINK20"}
    code = ("import fcs.icd, os\n"
            "from pymavlink import mavutil\n"
            "from fcs.icd.dialect_loader import load_dialect\n"
            "d = load_dialect()\n"
            "print(os.environ['MAVLINK20'], mavutil.mavlink20(), mavutil.mavlink.WIRE_PROTOCOL_VERSION)\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1", "True", "2.0"]
