"""Replay protection across restarts with the same key (MAVLink 2 signing spec; fcs.icd.replay_state).

A receiver in a new process refuses everything signed at or before its floor (the newest timestamp
its identity saved beside the key, or its own start), on every stream, while a peer that keeps running
across the restart is accepted; the state is written 0600, atomically, and a planted or broken state
file refuses the start. Codec-level, in this process, with injected clocks where the timing matters.
"""
from __future__ import annotations

import json
import os
import stat

import pytest

from fcs.icd import reasons as R
from fcs.icd.codec import FCS_COMPONENT_ID, FCS_SYSTEM_ID, PLANT_COMPONENT_ID, PLANT_SYSTEM_ID, fcs_codec, plant_codec
from fcs.icd.key_file import generate_key_file, load_key_file
from fcs.icd.replay_state import ReplayKeeper, ReplayStateError, load_replay_state, replay_state_path
from fcs.icd.signing import MAVLINK_EPOCH_UNIX_NS, SigningClock
from fcs.law.records import ActuatorCommand
from hostile import command


class Wall:
    """An injected wall clock [ns]."""

    def __init__(self, t_s: float) -> None:
        self.ns = MAVLINK_EPOCH_UNIX_NS + int(t_s * 1e9)

    def __call__(self) -> int:
        return self.ns


def _plant_process(key_path, wall):
    """A 'new plant process': its codec and its keeper, the state loaded beside the key."""
    key = load_key_file(key_path)
    enc, rx = plant_codec(key, SigningClock(wall))
    keeper = ReplayKeeper(load_replay_state(key_path, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID), rx.verifier, rx.clock)
    return enc, rx, keeper


def test_commands_of_a_previous_run_are_refused_by_a_new_plant_with_the_same_key(tmp_path):
    key_path = generate_key_file(tmp_path / "link.key")
    key = load_key_file(key_path)
    wall = Wall(1000.0)
    # run 1: the fcs's commands, captured by a sniffer, accepted by the first plant
    fcs_enc, _ = fcs_codec(key, SigningClock(wall))
    _, rx1, keeper1 = _plant_process(key_path, wall)
    captured = []
    for k in range(50):
        wall.ns += 1_000_000  # 1 ms per command
        captured.append(bytes(fcs_enc.encode_command(command(k))))
        assert rx1.decode(captured[-1], len(captured[-1]), ActuatorCommand()) == R.ACCEPTED
    keeper1.close()
    path = replay_state_path(key_path, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    saved = json.loads(path.read_text())
    assert saved["streams"] == {"0": rx1.verifier.stream_timestamps()[0]}
    # run 2, a second later: a new plant; the captured commands replayed, 0 accepted
    wall.ns += 1_000_000_000
    _, rx2, keeper2 = _plant_process(key_path, wall)
    assert keeper2.loaded
    out = ActuatorCommand()
    assert [rx2.decode(f, len(f), out) for f in captured] == [R.REPLAY] * len(captured)
    # the new run's fcs (a new process, signing now) is accepted
    fcs2_enc, _ = fcs_codec(key, SigningClock(wall))
    wall.ns += 1_000_000
    frame = bytes(fcs2_enc.encode_command(command(0)))
    assert rx2.decode(frame, len(frame), out) == R.ACCEPTED
    keeper2.close()


def test_the_floor_is_the_start_even_without_a_state_file_and_on_a_new_link_id(tmp_path):
    """A capture made seconds before the process started (within the spec's one-minute window for
    new streams) is refused; so is one on another link id (a stream this process never saw)."""
    key_path = generate_key_file(tmp_path / "link.key")
    key = load_key_file(key_path)
    wall = Wall(2000.0)
    from fcs.icd.codec import LinkEncoder
    old_link0 = bytes(LinkEncoder(key, FCS_SYSTEM_ID, FCS_COMPONENT_ID, 0, SigningClock(wall)).encode_command(command(1)))
    old_link7 = bytes(LinkEncoder(key, FCS_SYSTEM_ID, FCS_COMPONENT_ID, 7, SigningClock(wall)).encode_command(command(1)))
    wall.ns += 800_000_000  # 0.8 s later, a plant starts with no state file
    _, rx, keeper = _plant_process(key_path, wall)
    assert not keeper.loaded
    for frame in (old_link0, old_link7):
        assert rx.decode(frame, len(frame), ActuatorCommand()) == R.REPLAY
    keeper.close()


def test_a_peer_that_keeps_running_across_our_restart_is_accepted_and_we_sign_above_our_last(tmp_path):
    """fcs --resume: the fcs restarts with the same key while the plant flies on."""
    key_path = generate_key_file(tmp_path / "link.key")
    key = load_key_file(key_path)
    wall = Wall(3000.0)
    plant_enc, plant_rx = plant_codec(key, SigningClock(wall))
    enc1, rx1 = fcs_codec(key, SigningClock(wall))
    k1 = ReplayKeeper(load_replay_state(key_path, FCS_SYSTEM_ID, FCS_COMPONENT_ID), rx1.verifier, rx1.clock)
    for k in range(5):
        wall.ns += 1_000_000
        c = bytes(enc1.encode_command(command(k)))
        assert plant_rx.decode(c, len(c), ActuatorCommand()) == R.ACCEPTED
    last_sent = enc1.clock.timestamp_10us
    k1.capture()
    k1.close()
    wall.ns -= 5_000_000_000  # and the wall clock is even set back 5 s before the restart
    enc2, rx2 = fcs_codec(key, SigningClock(wall))
    k2 = ReplayKeeper(load_replay_state(key_path, FCS_SYSTEM_ID, FCS_COMPONENT_ID), rx2.verifier, rx2.clock)
    c = bytes(enc2.encode_command(command(5)))
    assert enc2.clock.timestamp_10us > last_sent
    assert plant_rx.decode(c, len(c), ActuatorCommand()) == R.ACCEPTED  # the running plant takes it
    from fcs.law.records import SensorSample
    from hostile import trim_sample
    s = bytes(plant_enc.encode_sensor(trim_sample(100)))
    assert rx2.decode(s, len(s), SensorSample()) == R.ACCEPTED  # and the resumed fcs takes the plant's
    k2.close()


@pytest.mark.parametrize("problem", ["corrupt", "world readable", "other owner", "fifo", "symlink"])
def test_a_broken_or_planted_state_file_refuses_the_start(tmp_path, problem):
    key_path = generate_key_file(tmp_path / "link.key")
    path = replay_state_path(key_path, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID)
    if problem == "fifo":
        os.mkfifo(path, 0o600)
    elif problem == "symlink":
        real = tmp_path / "real.json"
        real.write_text("{}")
        os.chmod(real, 0o600)
        path.symlink_to(real)
    else:
        path.write_text("not json" if problem == "corrupt" else
                        '{"format": "hsv-replay-state-1", "own_timestamp_10us": 0, "streams": {}}')
        os.chmod(path, 0o644 if problem == "world readable" else 0o600)
        if problem == "other owner":
            os.chown(path, 4242, 4242)
    with pytest.raises(ReplayStateError, match="replay state file"):
        load_replay_state(key_path, PLANT_SYSTEM_ID, PLANT_COMPONENT_ID)
