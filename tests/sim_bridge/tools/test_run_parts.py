"""The run folder holds one copy of each thing (issue 22): a part goes only when the merged file read
back holds all of it (sim_bridge/tools/cli/run_parts.py); otherwise it stays and the run says why."""
from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from hsv_harness import hsv
from sim_bridge.app.history import load_history, merge_histories, save_history
from sim_bridge.tools.cli.run_parts import HISTORY_PARTS, RRD_PARTS, drop_verified_parts, rrd_row_counts


def _histories(n_plant: int, n_fcs: int):
    plant = {"t_s": np.arange(n_plant) * 1e-3, "h_ft": np.linspace(0, 1, n_plant)}
    fcs = {"fcs_elevator_rad": np.full(n_fcs, np.nan)}
    fcs["fcs_elevator_rad"][5:] = 0.01
    return plant, fcs


def _write_parts(run, plant, fcs):
    save_history(run / "plant_history.npz", plant)
    save_history(run / "fcs_history.npz", fcs)
    save_history(run / "history.npz", merge_histories(plant, fcs))


def test_history_parts_the_merge_holds_are_removed(tmp_path):
    _write_parts(tmp_path, *_histories(50, 50))
    tidy = drop_verified_parts(tmp_path, rrd_merged=False)
    assert sorted(tidy["removed"]) == ["fcs_history.npz", "plant_history.npz"] and tidy["kept"] == {}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["history.npz"]
    assert len(load_history(tmp_path / "history.npz")["t_s"]) == 50


def test_a_part_the_merge_truncated_or_changed_is_kept_with_the_reason(tmp_path):
    _write_parts(tmp_path, *_histories(60, 50))        # the fcs stopped 10 steps early: plant rows cut
    tidy = drop_verified_parts(tmp_path, rrd_merged=False)
    assert tidy["removed"] == ["fcs_history.npz"] and "50 rows of t_s, the part 60" in tidy["kept"]["plant_history.npz"]
    assert (tmp_path / "plant_history.npz").exists()
    plant, fcs = _histories(40, 40)
    _write_parts(tmp_path, plant, fcs)
    save_history(tmp_path / "fcs_b_history.npz", {"fcs_elevator_rad": np.zeros(40)})  # a lane, not a copy
    tidy = drop_verified_parts(tmp_path, rrd_merged=False)
    assert "differs from it in fcs_elevator_rad" in tidy["kept"]["fcs_b_history.npz"]
    (tmp_path / "history.npz").write_bytes(b"not an npz")                      # a merge that failed
    save_history(tmp_path / "plant_history.npz", plant)
    assert "cannot be read back" in drop_verified_parts(tmp_path, rrd_merged=False)["kept"]["plant_history.npz"]
    assert (tmp_path / "plant_history.npz").exists()


def _rrd(path, rows: dict[str, int]) -> None:
    rec = rr.RecordingStream("hsv-hil-test", recording_id="parts")
    rec.save(str(path))
    for entity, n in rows.items():
        rec.send_columns(entity, indexes=[rr.TimeColumn("sim_time", duration=np.arange(n) * 0.01)],
                         columns=rr.Scalars.columns(scalars=np.arange(n, dtype=np.float64)))
    rec.flush()
    rec.disconnect()


def test_recordings_go_only_when_run_rrd_has_every_row_of_them(tmp_path):
    _rrd(tmp_path / "plant.rrd", {"/vehicle/h_ft": 30})
    _rrd(tmp_path / "fcs.rrd", {"/fcs/cmd/elevator_deg": 20})
    _rrd(tmp_path / "run.rrd", {"/vehicle/h_ft": 30, "/fcs/cmd/elevator_deg": 19})   # one row short
    assert rrd_row_counts(tmp_path / "fcs.rrd") == {"/fcs/cmd/elevator_deg": 20}
    tidy = drop_verified_parts(tmp_path, rrd_merged=True)
    assert tidy["removed"] == [] and "19 rows of /fcs/cmd/elevator_deg, the parts 20" in tidy["kept"]["fcs.rrd"]
    assert set(tidy["kept"]) == {"plant.rrd", "fcs.rrd"}
    _rrd(tmp_path / "run.rrd", {"/vehicle/h_ft": 30, "/fcs/cmd/elevator_deg": 20})
    assert drop_verified_parts(tmp_path, rrd_merged=False)["removed"] == []         # the merge failed: kept
    assert sorted(drop_verified_parts(tmp_path, rrd_merged=True)["removed"]) == ["fcs.rrd", "plant.rrd"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]


@pytest.mark.process
def test_a_lockstep_run_keeps_the_merged_files_and_drops_the_parts_unless_asked(tmp_path):
    args = ("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "2", "--no-plots", "--telemetry", "on")
    hsv(*args, "--out", str(tmp_path / "tidy"))
    names = {p.name for p in (tmp_path / "tidy").iterdir()}
    assert {"history.npz", "run.rrd", "metrics.json"} <= names and not names & {*HISTORY_PARTS, *RRD_PARTS}
    assert len(load_history(tmp_path / "tidy" / "history.npz")["t_s"]) == 2000
    hsv(*args, "--keep-parts", "--out", str(tmp_path / "kept"))
    names = {p.name for p in (tmp_path / "kept").iterdir()}
    assert {"plant_history.npz", "fcs_history.npz", "plant.rrd", "fcs.rrd", "history.npz", "run.rrd"} <= names
