"""Lockstep through the seeded fault proxy: the history of a lossy, duplicating, reordering link
equals a clean run's."""
import pytest

from hsv_harness import assert_same_history, hsv, load

pytestmark = pytest.mark.process


def test_lockstep_through_the_fault_proxy_with_loss_duplication_and_reordering(tmp_path):
    hsv("run", "--scenario", "fig6", "--mode", "lockstep", "--duration", "4", "--out", str(tmp_path / "clean"),
        "--no-plots", "--telemetry", "off")
    hsv("run", "--scenario", "fig6", "--mode", "lockstep", "--duration", "4", "--out", str(tmp_path / "faulty"),
        "--no-plots", "--telemetry", "off", "--faults", "loss=0.05,dup=0.02,reorder=0.05,seed=4")
    _, clean = load(tmp_path / "clean")
    m, faulty = load(tmp_path / "faulty")
    assert_same_history(clean, faulty)
    up, down = m["fault_proxy"]["up"], m["fault_proxy"]["down"]
    assert up["reordered"] > 20 and down["reordered"] > 20
    print("resends", m["resends"], "proxy up", up, "down", down)
