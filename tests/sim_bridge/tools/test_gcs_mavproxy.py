"""Acceptance: real MAVProxy (1.8.75, the test extras) on the ground-station port of a real-time run.

After the documented step (`hsv dialect install`, for a user whose home is a fresh folder), MAVProxy
detects the vehicle, shows its mode by name, reports < 1 % link loss, fetches a parameter by name
with the flight computer's value, gets COMMAND_ACK DENIED for a mode change and fails to set a
parameter; the flight is the same as a run without any ground station.
"""
import re
import signal
import subprocess

import numpy as np
import pytest

from hsv_harness import load
from gcs_harness import BIN, LineReader, env_with_home, finish, free_udp_port, install_dialect, realtime_run

pytestmark = [pytest.mark.slow, pytest.mark.realtime, pytest.mark.process]
DURATION_S = 10.0
LINK = re.compile(r"link 1 OK \((\d+) packets, \d+ bytes, [\d.]+s delay, (\d+) lost, ([\d.]+)% loss")


def test_mavproxy_sees_a_vehicle_that_answers_but_cannot_be_commanded(tmp_path):
    env = env_with_home(tmp_path / "home")
    said = install_dialect(env).stdout
    assert "mode names" in said and "hsv.xml" in said
    clean_metrics, _ = finish(realtime_run(tmp_path / "clean", DURATION_S))

    port = free_udp_port()
    # `repeat` runs each command first after its period: the fetch and the set come after MAVProxy has
    # downloaded the parameter list (it does so on its own once it sees the vehicle)
    cmd = ("repeat add 2 link; repeat add 3 long DO_SET_MODE 1 1; repeat add 5 param fetch PI_KP; "
           "repeat add 7 param set PI_KP 5")
    mp = subprocess.Popen([str(BIN / "mavproxy.py"), "--non-interactive", f"--master=udpin:127.0.0.1:{port}",
                           f"--cmd={cmd}"], cwd=tmp_path, env=env, stdin=subprocess.DEVNULL,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = LineReader(mp)
    try:
        assert out.wait_for(lambda lines: any("Waiting for heartbeat" in ln for ln in lines), 60), out.lines
        metrics, plant = finish(realtime_run(tmp_path / "gcs", DURATION_S, f"--plant-arg=--gcs-port={port}"))

        def done(lines):
            text = "\n".join(lines)
            return all(s in text for s in ("Detected vehicle 2:1", "Mode NORMAL", "PI_KP = 0.6000000",
                                           "Got COMMAND_ACK: DO_SET_MODE: DENIED", "Failed to set PI_KP to 5"))
        out.wait_for(done, 20)
    finally:
        mp.send_signal(signal.SIGTERM)
        try:
            mp.wait(20)
        except subprocess.TimeoutExpired:
            mp.kill()
            mp.wait(5)
    text = "\n".join(out.lines)
    print(text[-4000:])
    assert "Detected vehicle 2:1 on link 0" in text
    assert "Mode NORMAL" in text                         # the documented name, not ArduPlane's MANUAL
    assert "AP: hsv-hil: fig2 realtime" in text          # STATUSTEXT events are shown
    assert "Received 45 parameters" in text              # PARAM_REQUEST_LIST answered in full
    assert "PI_KP = 0.6000000" in text                   # fetched by name, the flight computer's gain
    assert "Got COMMAND_ACK: DO_SET_MODE: DENIED" in text
    assert "Failed to set PI_KP to 5 (invalid returned value 0.6" in text  # PARAM_SET refused
    links = [(int(n), int(lost), float(pct)) for n, lost, pct in LINK.findall(text)]
    n, lost, pct = max(links)
    assert n >= 200 and pct < 1.0, links                # MAVProxy's own loss figure, < 1 %
    gcs = plant["gcs"]
    assert gcs["rx"]["by_kind"].get("PARAM_SET", 0) >= 1 and gcs["param_sets_refused"] >= 1
    assert all(k.endswith((":DENIED", ":UNSUPPORTED")) for k in gcs["commands"]), gcs["commands"]
    assert gcs["commands"].get("DO_SET_MODE:DENIED", 0) >= 1
    # the flight is unaffected: the same trajectory as without a ground station, within 10 % of the
    # 1,000 ft altitude step. Real time on a shared 2-core VM is not bit-exact (commands that miss their
    # interval are held): two clean 10 s runs differ by 20-30 ft in altitude when the machine is idle,
    # up to about 70 ft and 0.6 ft/s at a load average of 4-7 (MAVProxy itself also takes CPU from the pair).
    assert not metrics["diverged"] and not clean_metrics["diverged"]
    a, b = load(tmp_path / "clean")[1], load(tmp_path / "gcs")[1]
    n = min(len(a["h_ft"]), len(b["h_ft"]))
    assert n >= 0.99 * DURATION_S * 1000
    assert np.max(np.abs(a["h_ft"][:n] - b["h_ft"][:n])) <= 100.0
    assert np.max(np.abs(a["V_fps"][:n] - b["V_fps"][:n])) <= 2.0  # the speed loop's settling band
    key = "altitude_max_deviation_ft"
    assert abs(metrics[key] - clean_metrics[key]) <= 0.1 * clean_metrics[key]
