"""The plant's commands by step: a slip's catch-up applies each command from its own step on."""
from sim_bridge.app.command_history import RING, CommandHistory


def test_each_step_gets_the_newest_command_for_a_step_at_most_its_own():
    h = CommandHistory(0.01, 0.2)
    assert h.at(5) == (0.01, 0.2)           # nothing pushed: the initial command
    h.push(10, 0.1, 0.3)
    assert h.at(9) == (0.01, 0.2)           # before the first command: the initial one still holds
    h.push(12, 0.2, 0.4)
    assert h.at(10) == (0.1, 0.3) and h.at(11) == (0.1, 0.3) and h.at(12) == (0.2, 0.4)
    assert h.at(100) == (0.2, 0.4)


def test_a_slip_longer_than_the_ring_uses_the_oldest_command_kept():
    h = CommandHistory(0.0, 0.0)
    for k in range(3 * RING):
        h.push(k, float(k), 0.5)
    oldest = 2 * RING
    assert h.at(oldest - 10) == (float(oldest), 0.5)
    assert h.at(3 * RING - 1) == (float(3 * RING - 1), 0.5)
