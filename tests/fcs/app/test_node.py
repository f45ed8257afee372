"""The fcs process's node over a real UDP link, driven by a test that plays the plant."""
import math

import pytest

from fcs.app.main import build_node
from fcs.app.options import FcsOptions
from fcs.icd.codec import plant_codec
from fcs.icd.endpoint import UdpEndpoint
from fcs.law.config import load_config
from fcs.law.mission import Mission, load_mission
from fcs.runtime.telemetry.readback import read_rrd
from fcs.runtime.telemetry.sink import SinkConfig
from hostile import trim_sample
from sim_bridge.plant.scenario import scenario_path


def _ukf_mission(seconds: float) -> Mission:
    m = load_mission(scenario_path("fig6"), duration_s=seconds)
    return Mission(m.name, m.duration_s, m.dt_s, m.schedule, load_config({"estimator": "ukf"}))


def test_the_task_table_follows_the_mission_and_the_features():
    key = bytes(range(32))
    plant = UdpEndpoint(0)
    opts = FcsOptions(scenario="-", key_file="-", plant_port=plant.port, no_checkpoint=True)
    node, link = build_node(_ukf_mission(1.0), opts, key, lambda _m: None, None)
    names = [t.name for t in node.tasks]
    assert names == ["control", "estimator", "link", "heartbeat", "link_status", "link_watch", "events", "gc"]
    est = node.tasks[1]
    assert (est.rate_hz, est.offset, est.budget_us) == (50.0, 5, 200.0)
    link.close()
    node_nn, link_nn = build_node(load_mission(scenario_path("fig6"), 1.0), opts, key, lambda _m: None, None)
    assert [t.name for t in node_nn.tasks] == ["control", "link", "heartbeat", "link_status", "link_watch",
                                                "events", "gc"]
    link_nn.close()
    plant.close()


@pytest.mark.process  # the telemetry drain is a process of its own
def test_a_ukf_covariance_reset_raises_a_telemetry_event_in_the_fcs_process(tmp_path):
    """The fcs process's own path: a bad covariance is reset by the UKF; the link task turns it into
    an ERROR event in the recording and a count in the summary."""
    key = bytes(range(32))
    plant = UdpEndpoint(0)
    enc, _ = plant_codec(key)
    opts = FcsOptions(scenario="-", key_file="-", plant_port=plant.port, no_checkpoint=True, no_blueprint=True)
    node, link = build_node(_ukf_mission(2.0), opts, key, lambda _m: None,
                            (SinkConfig(rrd_path=str(tmp_path / "fcs.rrd")), "reset-test"))
    plant.set_peer(link.ep.address)
    node.tlm.start()
    try:
        for k in range(600):
            if k == 300:
                node.fc.estimator.ukf.P[0, 0] = math.nan
            plant.send(enc.encode_sensor(trim_sample(k)))
            link.handle(link.ep.recv_wait(1.0))
            node.cycle(link.sample.step)
            while plant.recv_nowait() >= 0:
                pass
    finally:
        node.tlm.close()
        link.close()
        plant.close()
    assert node.fc.estimator.covariance_resets == 1 and node.estimator_resets == 1
    assert node.summary()["estimator_resets"] == 1
    events = read_rrd(tmp_path / "fcs.rrd").entities["/events"]
    hits = [(t, lvl) for t, lvl in zip(events.texts, events.levels) if "covariance" in t]
    assert len(hits) == 1 and hits[0][1] == "ERROR"
    assert math.isfinite(node.fc.est.alpha_rad)
