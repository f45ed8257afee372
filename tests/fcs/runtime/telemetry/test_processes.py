"""Real child processes: SIGKILL leaves a complete .rrd and no shared memory; two processes'
files merge into one run."""
import glob
import os
import signal
import subprocess
import sys
import time

import pytest

from sim_bridge.tools.telemetry.merge import MergeError, merge_rrd
from sim_bridge.tools.telemetry.readback import read_rrd
from fcs.runtime.telemetry.shm_segment import segment_prefix
import synthetic_telemetry
from synthetic_telemetry import example_fcs_schema, example_plant_schema

pytestmark = pytest.mark.process  # the recorder's drain is a process of its own


APP = "hsv-hil-test"


def start_synthetic(rrd, role, duration_s, recording_id, progress=None, realtime=True):
    cmd = [sys.executable, synthetic_telemetry.__file__, "--rrd", str(rrd), "--role", role,
           "--duration-s", str(duration_s), "--app-id", APP, "--recording-id", recording_id]
    if progress:
        cmd += ["--progress", str(progress)]
    if not realtime:
        cmd.append("--no-realtime")
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def read_progress(path):
    """(t_sim_ns, t_wall_ns, drain_pid, shm_name) of the child's last progress line."""
    t_sim, t_wall, drain_pid, shm_name = path.read_text().split()
    return int(t_sim), int(t_wall), int(drain_pid), shm_name


def process_exited(pid):
    """True once pid is gone or a zombie (an orphan's reaper may be slow or absent)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            state = fh.read().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


@pytest.mark.realtime
def test_sigkill_leaves_a_complete_rrd_up_to_the_last_push_and_no_shared_memory(tmp_path):
    rrd, progress = tmp_path / "killed.rrd", tmp_path / "progress.txt"
    proc = start_synthetic(rrd, "fcs", 60.0, "rid-kill", progress)
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:  # wait until ~2.3 s of telemetry were pushed
            if progress.exists() and read_progress(progress)[0] >= 2_300_000_000:
                break
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        else:
            pytest.fail("child did not reach 2.3 s of simulated time within 30 s")
        proc.send_signal(signal.SIGKILL)
        t_kill_wall = time.time_ns()
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    last_sim_ns, _, drain_pid, shm_name = read_progress(progress)  # <= 50 ms before the kill
    assert drain_pid != proc.pid and shm_name.startswith(segment_prefix(proc.pid))

    # The orphaned drain process notices, finishes the recording and removes the block.
    deadline = time.monotonic() + 20.0
    while not process_exited(drain_pid):
        assert time.monotonic() < deadline, "drain process still running 20 s after the kill"
        time.sleep(0.05)
    assert not os.path.exists(f"/dev/shm/{shm_name}")
    assert not glob.glob(f"/dev/shm/{segment_prefix(proc.pid)}*")

    data = read_rrd(rrd)
    assert data.has_footer  # closed cleanly although its producer was SIGKILLed
    assert data.recordings == [(APP, "rid-kill")]
    assert data.has_blueprint
    last_kept_ns = last_sim_ns - last_sim_ns % 10_000_000  # the 100 Hz row at or before it
    for path in example_fcs_schema().paths:
        entity = data.entities[path]
        assert entity.n_rows >= 200, path
        # Every row pushed before the last progress note is there, and rows reach to within
        # 0.1 s of the kill on the wall clock ...
        assert entity.sim_time_ns[-1] >= last_kept_ns, path
        assert entity.wall_time_ns[-1] >= t_kill_wall - 100_000_000, path
        # ... and nothing before that was lost: a contiguous 100 Hz grid from t = 0.
        assert list(entity.sim_time_ns) == [10_000_000 * k for k in range(entity.n_rows)], path
    assert data.entities["/telemetry/dropped_rows"].values[-1] == 0.0


def test_two_processes_merge_into_one_recording(tmp_path):
    fcs_rrd, plant_rrd, merged = tmp_path / "fcs.rrd", tmp_path / "plant.rrd", tmp_path / "run.rrd"
    procs = [start_synthetic(fcs_rrd, "fcs", 1.5, "rid-merge", realtime=False),
             start_synthetic(plant_rrd, "plant", 1.5, "rid-merge", realtime=False)]
    for proc in procs:
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err

    for compact in (True, False):
        method = merge_rrd([fcs_rrd, plant_rrd], merged, compact=compact)
        assert method == ("optimize" if compact else "merge")
        data = read_rrd(merged)
        assert data.recordings == [(APP, "rid-merge")]   # ONE recording for the run
        assert data.has_blueprint
        for path in example_fcs_schema().paths + example_plant_schema().paths:
            assert data.rows(path) == 150, (compact, path)  # 1.5 s at 100 Hz, both processes
            assert data.entities[path].static["SeriesLines:names"], path
        assert data.rows("/events") == 2 * (2 + 2)  # per process: 2 scenario steps, 2 at midpoint
        # The dashboard covers both processes and references only entities that have data.
        views = {v.name: v for v in data.blueprint_views}
        assert views["Events"].view_class == "TextLog" and views["Events"].origin == "/events"
        assert views["Altitude [ft]"].queries == ["/vehicle/state/h_ft", "/fcs/cmd/h_cmd_ft",
                                                  "/fcs/cmd/h_filtered_ft", "/fcs/estimate/h_ft"]
        for view in views.values():
            if view.view_class == "TimeSeries":
                for path in view.queries:
                    assert data.rows(path) > 0, (view.name, path)
        merged.unlink()

    assert merge_rrd([fcs_rrd, plant_rrd], merged, use_cli=False) == "python"
    data = read_rrd(merged)
    assert data.recordings == [(APP, "rid-merge")] and not data.has_blueprint
    for path in example_fcs_schema().paths + example_plant_schema().paths:
        assert data.rows(path) == 150, path


def test_merge_refuses_bad_inputs(tmp_path):
    real = tmp_path / "a.rrd"
    with pytest.raises(MergeError, match="not found"):
        merge_rrd([real], tmp_path / "out.rrd")
    real.write_bytes(b"not an rrd file at all")
    with pytest.raises(MergeError, match="also an input"):
        merge_rrd([real], real)
    with pytest.raises(MergeError, match="failed"):
        merge_rrd([real], tmp_path / "out.rrd")
    assert not (tmp_path / "out.rrd").exists() and not list(tmp_path.glob(".out.rrd.*.tmp*"))  # no temp file left
    with pytest.raises(MergeError, match="at least one"):
        merge_rrd([], tmp_path / "out.rrd")
