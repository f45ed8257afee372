"""The ground-station port on its own: a real UDP socket on 127.0.0.1 and a client speaking MAVLink,
the port driven step by step from a VehicleStatus with a fake clock (so budgets are exact)."""
import os
import re
import socket
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fcs.law.config import FcsConfig, load_config  # noqa: E402
from fcs.icd.dialect_loader import load_dialect  # noqa: E402
from fcs.icd.signing import SigningClock, key_hash, signature  # noqa: E402
from fcs.runtime.process.options import StartupError  # noqa: E402
from fcs.app.parameters import parameter_values  # noqa: E402
from fcs.icd.parameters import PARAMS  # noqa: E402
from sim_bridge.app.gcs_params import ParamTable  # noqa: E402
from sim_bridge.app.gcs_options import gcs_key  # noqa: E402
from sim_bridge.app.options import parse_options as plant_options  # noqa: E402
from sim_bridge.app.gcs_port import GcsPort  # noqa: E402
from sim_bridge.app.gcs_status import MODE_NAMES, VehicleStatus  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
D = load_dialect()


class FakeClock:
    def __init__(self) -> None:
        self.t = 1_000_000_000

    def __call__(self) -> int:
        return self.t


class Client:
    """A ground station: receives the port's frames, sends requests from system 255."""

    def __init__(self, key: bytes | None = None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.0)
        self.port = self.sock.getsockname()[1]
        self.mav = D.MAVLink(None, srcSystem=255, srcComponent=190)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 3
            self.mav.signing.timestamp = SigningClock().next_send()  # now, in 10 us units since 2015
        self.frames: list[bytes] = []

    def send(self, msg, to_port: int) -> bytes:
        b = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sock.sendto(b, ("127.0.0.1", to_port))
        return b

    def drain(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                return out
            self.frames.append(data)
            out.append(D.MAVLink(None).decode(bytearray(data)))

    def close(self) -> None:
        self.sock.close()


def status(**kw) -> VehicleStatus:
    s = VehicleStatus(1000)
    s.V_fps, s.h_ft, s.gamma_rad, s.alpha_rad, s.throttle = 15060.0, 110000.0, 0.01, 0.0312, 0.176
    s.fcs_mode, s.sensors_valid = 0, 0b111111
    for k, v in kw.items():
        setattr(s, k, v)
    return s


def run(port: GcsPort, clock: FakeClock, s: VehicleStatus, steps: int, dt_ns: int = 1_000_000) -> None:
    for _ in range(steps):
        clock.t += dt_ns
        s.t_us += dt_ns // 1000
        port.service(s)


@pytest.fixture
def pair():
    client = Client()
    clock = FakeClock()
    port = GcsPort(D, ParamTable.from_values(parameter_values(FcsConfig())), client.port, rate_hz=10, clock_ns=clock, title="test")
    yield port, client, clock
    port.close()
    client.close()


def by_type(msgs, name):
    return [m for m in msgs if m.get_type() == name]


def test_heartbeat_modes_events_and_own_sequence_numbers_per_stream(pair):
    port, client, clock = pair
    s = status()
    s.fcs_heartbeat_ns = clock.t
    run(port, clock, s, 1500)
    msgs = client.drain()
    hb = [m for m in by_type(msgs, "HEARTBEAT") if m.get_srcComponent() == 1]
    assert hb and all(m.type == D.MAV_TYPE_GENERIC and m.autopilot == D.MAV_AUTOPILOT_GENERIC for m in hb)
    assert hb[0].custom_mode == 0 and hb[0].base_mode & D.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb[0].system_status == D.MAV_STATE_ACTIVE
    first = next(m for m in msgs if m.get_type() == "HEARTBEAT")
    assert first.get_srcComponent() == 1  # the vehicle first: a ground station locks onto it
    fcs_hb = [m for m in by_type(msgs, "HEARTBEAT") if m.get_srcComponent() == 191]
    assert fcs_hb and fcs_hb[0].type == D.MAV_TYPE_ONBOARD_CONTROLLER
    for name in ("SYS_STATUS", "ATTITUDE", "VFR_HUD", "LOCAL_POSITION_NED", "ALTITUDE", "GLOBAL_POSITION_INT"):
        assert 1 <= len(by_type(msgs, name)) <= 16, name
    texts = [m.text for m in by_type(msgs, "STATUSTEXT")]
    assert texts[:2] == ["hsv-hil: test", "flight computer online"]
    # the plant's failsafe, the flight computer's safe mode, a restart, divergence: each an event,
    # and the vehicle's mode changes at once (a HEARTBEAT in the same call)
    for change, mode, text in ((dict(failsafe=1), "HOLD", "plant failsafe HOLD"),
                               (dict(failsafe=2), "TRIM", "plant failsafe TRIM"),
                               (dict(failsafe=0, fcs_mode=1), "SAFE", "plant failsafe cleared"),
                               (dict(fcs_mode=0), "NORMAL", "flight computer: safe mode off")):
        for k, v in change.items():
            setattr(s, k, v)
        run(port, clock, s, 1)
        got = client.drain()
        hb_now = [m for m in by_type(got, "HEARTBEAT") if m.get_srcComponent() == 1]
        assert hb_now and MODE_NAMES[hb_now[0].custom_mode] == mode, (change, got)
        run(port, clock, s, 5)
        assert any(m.text.startswith(text) for m in by_type(got + client.drain(), "STATUSTEXT")), text
    s.fcs_restarts = 1
    s.diverged = "alpha beyond 30 deg at t = 12.3 s (the envelope of the model, sim_bridge/plant/plant_sim.py)"
    run(port, clock, s, 10)
    got = client.drain()
    texts = [m for m in by_type(got, "STATUSTEXT")]
    assert any(m.text == "flight computer restarted (new address)" for m in texts)
    chunks = [m for m in texts if m.id != 0]  # the long divergence text: chunks sharing one id
    assert [m.chunk_seq for m in chunks] == [0, 1, 2] and len({m.id for m in chunks}) == 1
    assert "".join(m.text for m in chunks) == "vehicle left the envelope: " + s.diverged
    port.finish("end of run: test")
    end = client.drain()
    assert by_type(end, "STATUSTEXT")[-1].text == "end of run: test"
    assert by_type(end, "HEARTBEAT")[-1].custom_mode == MODE_NAMES.index("ENDED")
    # sequence numbers: every stream counts on by one, so a ground station's loss figure is honest
    seqs: dict = {}
    for f in client.frames:
        seqs.setdefault((f[5], f[6]), []).append(f[4])
    assert set(seqs) == {(2, 1), (2, 191)}
    for stream, sq in seqs.items():
        assert all((b - a) % 256 == 1 for a, b in zip(sq, sq[1:])), stream


def test_mach_15_travels_in_float_fields_and_the_int16_velocity_saturates(pair):
    port, client, clock = pair
    run(port, clock, status(), 300)
    msgs = client.drain()
    V_mps = 15060.0 * 0.3048
    lp = by_type(msgs, "LOCAL_POSITION_NED")[-1]
    assert lp.vy == pytest.approx(V_mps * 0.99995, rel=1e-4) and lp.z == pytest.approx(-33528.0, abs=0.1)
    assert lp.y > 0.2 * V_mps * 0.9  # downrange integrated over the simulated time
    hud = by_type(msgs, "VFR_HUD")[-1]
    assert hud.airspeed == pytest.approx(V_mps, rel=1e-6) and hud.throttle == 18
    assert by_type(msgs, "ALTITUDE")[-1].altitude_amsl == pytest.approx(33528.0, abs=0.1)
    assert by_type(msgs, "GLOBAL_POSITION_INT")[-1].vy == 32767  # int16 cm/s: saturated, as documented
    st = by_type(msgs, "SYS_STATUS")[-1]
    bits = D.MAV_SYS_STATUS_SENSOR_3D_GYRO | D.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE | \
        D.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | D.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    assert st.onboard_control_sensors_present & bits == bits and st.onboard_control_sensors_health & bits == bits


def test_parameters_are_the_flight_computers_gains_and_read_only(pair):
    port, client, clock = pair
    table = ParamTable.from_values(parameter_values(FcsConfig()))
    run(port, clock, status(), 2)
    client.drain()
    client.send(D.MAVLink_param_request_list_message(2, 1), port.port)
    run(port, clock, status(), 40)
    values = {m.param_id: (m.param_value, m.param_index, m.param_count) for m in by_type(client.drain(), "PARAM_VALUE")}
    assert len(values) == len(PARAMS) == len(table)
    assert values["PI_KP"][0] == pytest.approx(0.6, rel=1e-6) and values["PI_KP"][2] == len(PARAMS)
    assert values["DSC_ALPHA1"][0] == 10.0 and values["SMO_K_H"][0] == 1000.0
    assert sorted(v[1] for v in values.values()) == list(range(len(PARAMS)))
    client.send(D.MAVLink_param_request_read_message(2, 1, b"GUID_K_HF", -1), port.port)
    client.send(D.MAVLink_param_request_read_message(2, 1, b"", 9), port.port)
    client.send(D.MAVLink_param_request_read_message(2, 1, b"NO_SUCH", -1), port.port)
    client.send(D.MAVLink_param_set_message(2, 1, b"PI_KP", 5.0, D.MAV_PARAM_TYPE_REAL32), port.port)
    client.send(D.MAVLink_param_set_message(2, 1, b"NOPE", 5.0, D.MAV_PARAM_TYPE_REAL32), port.port)
    client.send(D.MAVLink_param_set_message(7, 1, b"PI_KP", 5.0, D.MAV_PARAM_TYPE_REAL32), port.port)  # not us
    run(port, clock, status(), 10)
    got = client.drain()
    pv = [(m.param_id, round(m.param_value, 6)) for m in by_type(got, "PARAM_VALUE")]
    assert pv == [("GUID_K_HF", 0.15), ("PI_KI", 0.8), ("PI_KP", 0.6)]  # the set answered with the unchanged value
    errs = [(m.param_id, m.error) for m in by_type(got, "PARAM_ERROR")]
    assert errs == [("NO_SUCH", D.MAV_PARAM_ERROR_DOES_NOT_EXIST), ("PI_KP", D.MAV_PARAM_ERROR_READ_ONLY),
                    ("NOPE", D.MAV_PARAM_ERROR_DOES_NOT_EXIST)]
    assert port.params.values == table.values
    s = port.summary()
    assert s["param_sets_refused"] == 2 and s["rx"]["not_for_us"] == 1 and s["rx"]["by_kind"]["PARAM_SET"] == 3
    cfg = load_config({"pi": {"kp_per_fps": 0.75}, "estimator": "ukf"})
    t2 = ParamTable()
    for name, v in zip((p[0] for p in PARAMS), parameter_values(cfg)):  # as the plant takes them from the fcs
        assert t2.set_value(name, v)
    assert t2.values[t2.index_of("PI_KP")] == 0.75 and t2.values[t2.index_of("FCS_ESTIMATOR")] == 3.0
    assert not t2.set_value("NO_SUCH", 1.0) and t2.received == len(PARAMS)


def test_commands_are_refused_and_read_requests_answered(pair):
    port, client, clock = pair
    run(port, clock, status(), 2)
    client.drain()
    sends = [(D.MAV_CMD_DO_SET_MODE, 1, D.MAV_RESULT_DENIED), (D.MAV_CMD_COMPONENT_ARM_DISARM, 0, D.MAV_RESULT_DENIED),
             (D.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, D.MAV_RESULT_DENIED),
             (D.MAV_CMD_GET_HOME_POSITION, 0, D.MAV_RESULT_UNSUPPORTED), (60000, 0, D.MAV_RESULT_UNSUPPORTED),
             (D.MAV_CMD_REQUEST_MESSAGE, D.MAVLINK_MSG_ID_AUTOPILOT_VERSION, D.MAV_RESULT_ACCEPTED),
             (D.MAV_CMD_REQUEST_MESSAGE, D.MAVLINK_MSG_ID_SYS_STATUS, D.MAV_RESULT_UNSUPPORTED)]
    for cmd, p1, _ in sends:
        client.send(D.MAVLink_command_long_message(2, 1, cmd, 0, p1, 0, 0, 0, 0, 0, 0), port.port)
    client.send(D.MAVLink_command_int_message(2, 1, 0, D.MAV_CMD_DO_REPOSITION, 0, 0, 0, 0, 0, 0, 0, 0, 0), port.port)
    client.send(D.MAVLink_mission_request_list_message(2, 1, 0), port.port)
    run(port, clock, status(), 20)
    got = client.drain()
    acks = [(m.command, m.result, m.target_system) for m in by_type(got, "COMMAND_ACK")]
    assert acks == [(c, r, 255) for c, _, r in sends] + [(D.MAV_CMD_DO_REPOSITION, D.MAV_RESULT_DENIED, 255)]
    assert len(by_type(got, "AUTOPILOT_VERSION")) == 1 and by_type(got, "MISSION_COUNT")[0].count == 0
    assert port.summary()["commands"]["DO_SET_MODE:DENIED"] == 1


def test_reads_are_bounded_per_step_and_per_second_and_every_datagram_is_counted():
    client = Client()
    clock = FakeClock()
    port = GcsPort(D, ParamTable.from_values(parameter_values(FcsConfig())), client.port, clock_ns=clock, rx_per_step=4, rx_per_s=100)
    try:
        s = status()
        run(port, clock, s, 1)
        n_sent = 2000
        junk = client.send(D.MAVLink_param_set_message(2, 1, b"PI_KP", 9.0, 9), port.port)
        for i in range(n_sent - 1):
            client.sock.sendto(bytes([0xFD]) + os.urandom(i % 40) if i % 2 else junk, ("127.0.0.1", port.port))
        run(port, clock, s, 1)
        assert port.rx_datagrams - 0 <= 4  # per step
        run(port, clock, s, 999)            # one second more of steps
        read_in_1s = port.rx_datagrams
        assert 100 <= read_in_1s <= 4 + 10 + 100 + 1  # burst + rate
        port.finish()
        summ = port.summary()["rx"]
        assert summ["kernel_dropped"] is not None and summ["kernel_dropped"] > 0  # the 64 KiB buffer overflowed
        assert sum(summ["by_kind"].values()) == summ["datagrams"]
        assert summ["datagrams"] + summ["kernel_dropped"] == n_sent
        assert summ["read_at_end_unanswered"] == summ["datagrams"] - read_in_1s
        assert summ["budget_deferrals"] > 0
        assert port.params.values == ParamTable.from_values(parameter_values(FcsConfig())).values
    finally:
        port.close()
        client.close()


def test_signing_required_refuses_unsigned_forged_and_replayed_and_signs_its_own_frames():
    key, other = bytes(range(32)), bytes(range(1, 33))
    good, bad, plain = Client(key), Client(other), Client()
    clock = FakeClock()
    port = GcsPort(D, ParamTable.from_values(parameter_values(FcsConfig())), good.port, signing="require", key=key, clock_ns=clock)
    try:
        run(port, clock, status(), 2)
        req = D.MAVLink_param_request_read_message(2, 1, b"PI_KP", -1)
        frame = good.send(req, port.port)
        good.sock.sendto(frame, ("127.0.0.1", port.port))   # the same frame again: a replay
        bad.send(req, port.port)
        plain.send(req, port.port)
        run(port, clock, status(), 20)
        kinds = port.summary()["rx"]["by_kind"]
        assert kinds["PARAM_REQUEST_READ"] == 1 and kinds["replay"] == 1
        assert kinds["bad_signature"] == 1 and kinds["unsigned_refused"] == 1
        assert len(by_type(good.drain(), "PARAM_VALUE")) == 1
        assert not bad.drain() and not plain.drain()  # refused requests get no answer
        kh = key_hash(key)
        assert good.frames and all(f[2] & 1 and signature(kh, f[:-6]) == f[-6:] for f in good.frames)
    finally:
        port.close()
        for c in (good, bad, plain):
            c.close()


def test_ground_station_options_are_checked(tmp_path):
    from fcs.icd.key_file import generate_key_file
    link = generate_key_file(tmp_path / "link.key").read_bytes()
    base = ["--scenario", "fig2", "--key-file", str(tmp_path / "link.key"), "--gcs-port", "14550"]
    with pytest.raises(StartupError, match="needs --gcs-key-file"):
        gcs_key(plant_options(base + ["--gcs-signing", "sign"]), link)
    with pytest.raises(StartupError, match="HIL link's key"):
        gcs_key(plant_options(base + ["--gcs-signing", "require", "--gcs-key-file", str(tmp_path / "link.key")]), link)
    with pytest.raises(StartupError, match="gcs-rx-per-s"):
        plant_options(base + ["--gcs-rx-per-s", "0"])
    key = gcs_key(plant_options(base + ["--gcs-signing", "sign", "--gcs-key-file",
                                        str(generate_key_file(tmp_path / "gcs.key"))]), link)
    assert len(key) == 32 and key != link
    assert gcs_key(plant_options(base), link) is None


def test_the_docs_document_every_parameter_mode_and_the_signing_of_the_port():
    text = (ROOT / "docs" / "ground-station.md").read_text()
    for name, _path, _unit, _what in PARAMS:
        assert re.search(rf"\|\s*`{name}`\s*\|", text), name
        assert len(name) <= 16
    assert len({p[0] for p in PARAMS}) == len(PARAMS)
    for name in MODE_NAMES:
        assert f"`{name}`" in text, name
    assert "--gcs-signing" in text
    from sim_bridge.app.options import build_parser
    help_text = build_parser().format_help()
    assert "--gcs-signing" in help_text and "unsigned" in help_text.lower()


@pytest.mark.process
def test_keygen_from_a_passphrase_gives_mavproxys_signing_key(tmp_path):
    import hashlib
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "keygen", "--from-passphrase",
                        str(tmp_path / "gcs.key")], input="a-long-gcs-passphrase\n", capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from fcs.icd.key_file import load_key_file
    assert load_key_file(tmp_path / "gcs.key") == hashlib.sha256(b"a-long-gcs-passphrase").digest()
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "keygen", "--from-passphrase",
                        str(tmp_path / "short.key")], input="short\n", capture_output=True, text=True)
    assert r.returncode == 2 and "at least 8" in r.stderr and not (tmp_path / "short.key").exists()
