"""`hsv tlog RUN_DIR`: the summary of a real lockstep run's traffic.tlog, CSV/Parquet export with units
in the column names, and clear refusals (exit 2) of missing, truncated and corrupt input."""
import csv
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from hsv_harness import hsv, load

pytestmark = [pytest.mark.slow, pytest.mark.process]


def tlog_cmd(*args):
    return subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "tlog", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("tlogcmd") / "run"
    hsv("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "1.5", "--no-plots", "--telemetry", "off",
        "--out", str(out))
    return out


def test_summary_counts_sources_gaps_signatures_and_rejects(run_dir):
    r = tlog_cmd(str(run_dir), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    plant = json.loads((run_dir / "plant_summary.json").read_text())
    by = {(t["type"], t["sysid"], t["compid"]): t for t in s["by_type"]}
    assert by[("HSV_SENSOR", 2, 1)]["count"] >= 1500 and by[("HSV_ACTUATOR", 1, 1)]["count"] >= 1500
    assert by[("HEARTBEAT", 1, 1)]["count"] >= 1
    assert s["records"] == plant["tlog_frames"] and s["records"] == sum(t["count"] for t in s["by_type"])
    # the plant logs what it sends and the authentic frames it accepts: the flight computer's frames it
    # refused (duplicates answering a resent sample) are the only gaps of stream 1:1
    refused = sum(v for k, v in plant["rejects"].items() if k not in ("accepted", "other"))
    assert s["streams"]["2:1"]["lost"] == 0 and s["streams"]["1:1"]["lost"] == refused
    sensor = s["steps"]["HSV_SENSOR"]
    assert sensor["first"] == 0 and sensor["last"] == 1500 and sensor["missing"] == 0
    assert sensor["repeats"] == sensor["frames"] - 1501  # resends and the end-of-run repeats
    assert s["steps"]["HSV_ACTUATOR"]["missing"] == 0
    for stream in ("1:1", "2:1"):
        sig = s["signatures"][stream]
        assert sig["verified"] == s["streams"][stream]["frames"] and sig["bad"] == 0
    assert set(s["rejects"]) == {"plant", "fcs"}
    text = tlog_cmd(str(run_dir)).stdout
    assert "HSV_SENSOR" in text and "2:1" in text and "lost 0 (0.00 %)" in text and "verified, 0 bad" in text


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_has_units_in_column_names_and_the_values_of_the_run(run_dir, tmp_path, fmt):
    r = tlog_cmd(str(run_dir), "--export", fmt, "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    path = tmp_path / f"hsv_sensor.{fmt}"
    if fmt == "csv":
        with open(path) as fh:
            rows = list(csv.DictReader(fh))
        cols = {k: np.array([float(row[k]) for row in rows]) for k in rows[0]}
    else:
        import pyarrow.parquet as pq
        t = pq.read_table(path)
        cols = {k: np.asarray(t.column(k).to_numpy(), dtype=float) for k in t.column_names}
    for name in ("tlog_time_us", "sim_time_us", "step", "airspeed_mps", "altitude_m", "pitch_rate_radps",
                 "flight_path_angle_rad", "angle_of_attack_rad", "pitch_rad", "elevator_applied_rad",
                 "throttle_applied", "valid_mask", "plant_flags"):
        assert name in cols, name
    _, hist = load(run_dir)
    steps = cols["step"].astype(int)
    first = np.unique(steps, return_index=True)[1]
    k = steps[first][:-1]  # without the end-of-run sample
    assert np.array_equal(k, np.arange(1500))
    h_m = cols["altitude_m"][first][:-1]
    assert np.allclose(h_m / 0.3048, hist["h_ft"][k], atol=1e-6)  # altitude travels as float64
    assert np.allclose(cols["airspeed_mps"][first][:-1] / 0.3048, hist["V_fps"][k], rtol=1e-6)
    act = tmp_path / f"hsv_actuator.{fmt}"
    assert act.exists()
    if fmt == "csv":
        header = act.read_text().splitlines()[0].split(",")
        assert {"elevator_rad", "throttle", "step", "mode"} <= set(header)


def test_bad_input_is_refused_clearly_with_exit_2(run_dir, tmp_path):
    r = tlog_cmd(str(tmp_path / "nope"))
    assert r.returncode == 2 and "no such run folder" in r.stderr
    cut = tmp_path / "cut"
    cut.mkdir()
    data = (run_dir / "traffic.tlog").read_bytes()
    (cut / "traffic.tlog").write_bytes(data[:-7])
    r = tlog_cmd(str(cut))
    assert r.returncode == 2 and "truncated at byte" in r.stderr, r.stderr
    r = tlog_cmd(str(cut), "--allow-truncated")
    assert r.returncode == 0 and "frames over" in r.stdout
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "traffic.tlog").write_bytes(data[:64] + b"\x00" * 9 + b"garbage" * 20)
    r = tlog_cmd(str(bad))
    assert r.returncode == 2 and "corrupt at byte" in r.stderr, r.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "traffic.tlog").write_bytes(b"")
    r = tlog_cmd(str(empty))
    assert r.returncode == 2 and "empty" in r.stderr
    shutil.copy2(run_dir / "traffic.tlog", tmp_path / "alone.tlog")
    r = tlog_cmd(str(tmp_path / "alone.tlog"))
    assert r.returncode == 0 and "not checked" in r.stdout  # a bare file: no key beside it


def test_export_into_a_non_empty_folder_keeps_its_files_and_never_writes_through_a_link(run_dir, tmp_path):
    """--out is an export folder (RUN_DIR by default, never empty): the export goes beside what is there,
    replaces its own files atomically, and refuses (exit 2, one line) to write through a planted link."""
    out = tmp_path / "exports"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    for _ in range(2):                          # the second export replaces the first
        r = tlog_cmd(str(run_dir), "--export", "csv", "--out", str(out))
        assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["hsv_actuator.csv", "hsv_sensor.csv", "notes.txt"]
    assert (out / "notes.txt").read_text() == "mine\n"
    victim = tmp_path / "victim.txt"
    victim.write_text("not yours\n")
    (out / "hsv_sensor.csv").unlink()
    (out / "hsv_sensor.csv").symlink_to(victim)
    r = tlog_cmd(str(run_dir), "--export", "csv", "--out", str(out))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a regular file" in r.stderr, r.stderr
    assert victim.read_text() == "not yours\n"
