"""LaneArbiter (sim_bridge.app.lanes) with injected time: every transition of the plant's lane choice.

A `Bench` drives one arbiter the way the plant does in real time: every 1 ms an update (the plant's
cycle), the active lane's command when it answers, each lane's HSV_LANE_STATUS at 50 Hz with the
step it has run. Nothing reads a clock; times are ns from 0.
"""
import pytest

from sim_bridge.app.lanes import NO_SYNC, LaneArbiter

MS = 1_000_000
A, B = 0, 1


class Bench:
    """The plant's cycle at 1 kHz around one arbiter; `alive` says which lanes answer (and report)."""

    def __init__(self, **kw) -> None:
        self.arb = LaneArbiter(2, **{"switch_ms": 30.0, **kw})     # the figures below are for 30 ms
        self.t = 0
        self.k = 0
        self.alive = {A: True, B: True}
        self.runs = {A: True, B: True}   # a lane that runs its law on the samples (its status step follows)
        self.sync = {A: NO_SYNC, B: NO_SYNC}
        self.refused_after: list[tuple[int, int]] = []
        self.arb.arm(0)

    def cycle(self, plant_ran: bool = True) -> bool:
        """One plant cycle of 1 ms: arbitrate, publish sample k, the lanes answer; True on a switch."""
        self.t += MS
        if not plant_ran:
            return False
        switched = self.arb.update(self.t, self.k)
        self.arb.awake(self.t)
        for lane in (A, B):
            if not self.alive[lane]:
                continue
            if self.k % 20 == 10 * lane:     # 50 Hz status, the lanes 10 ms apart
                self.arb.status(lane, self.t, self.k if self.runs[lane] else self.k - 1000, self.sync[lane])
            if lane == self.arb.active and self.runs[lane]:
                if not self.arb.command(lane, self.t + 200_000, self.k):
                    self.refused_after.append((lane, self.k))
        self.k += 1
        return switched

    def run(self, ms: int, **kw) -> list[int]:
        """ms cycles; the steps at which the active lane changed."""
        return [self.k - 1 for _ in range(ms) if self.cycle(**kw)]


def test_the_default_switch_threshold_is_35_ms():
    assert LaneArbiter(2).switch_ns == 35_000_000


def test_bad_configurations_are_refused():
    with pytest.raises(ValueError):
        LaneArbiter(3)
    for kw in ({"switch_ms": 0}, {"alive_ms": -1}, {"startup_grace_ms": -1}, {"fresh_ms": 0}, {"steady_ms": -1},
               {"awake_cap_ms": 0}, {"sync_window_steps": -1}):
        with pytest.raises(ValueError):
            LaneArbiter(2, **kw)


def test_one_lane_and_an_unarmed_arbiter_never_switch():
    one = LaneArbiter(1)
    one.arm(0)
    assert not one.update(10_000 * MS, 10_000) and one.active == A
    two = LaneArbiter(2)
    two.status(B, 5_000 * MS, 100)
    assert not two.update(10_000 * MS, 0) and two.active == A   # no sample out yet: nothing is judged


def test_a_healthy_primary_keeps_the_vehicle_for_a_minute():
    b = Bench()
    assert b.run(60_000) == []
    s = b.arb.summary()
    assert s["switch_overs"] == 0 and s["commands_applied"]["A"] == 60_000 and s["commands_refused_not_active"]["B"] == 0
    assert s["command_gaps_ms"]["max"] == 1.0 and s["command_gaps_ms"]["count"] == 59_999


def test_a_dead_primary_is_deposed_after_switch_ms_of_silence_and_the_standby_takes_over():
    b = Bench()
    b.run(2_000)
    b.alive[A] = False
    last_a = b.k - 1
    steps = b.run(100)
    assert len(steps) == 1
    sw = b.arb.switches[0]
    # silent from its last command (t of step last_a + 0.2 ms): the first update beyond 30 ms of awake time
    assert steps[0] == last_a + 31 and sw["from"] == "A" and sw["to"] == "B"
    assert 30.0 < sw["awake_silence_ms"] <= 31.0 and 30.0 < sw["silence_ms"] <= 31.0
    # B answers the first sample that says it is active: the takeover gap is the silence plus one period
    assert sw["first_command_step"] == steps[0] and sw["takeover_gap_ms"] == pytest.approx(31.0)
    assert b.arb.active == B and b.refused_after == []


def test_the_primary_gets_until_switch_ms_not_a_cycle_less():
    b = Bench(switch_ms=30.0)
    b.run(2_000)
    b.alive[A] = False
    assert b.run(29) == []
    b.alive[A] = True          # back after 30 ms of silence (its next command 30 ms after the last): still the primary
    assert b.run(5_000) == [] and b.arb.active == A
    assert b.arb.summary()["max_awake_silence_ms"] == pytest.approx(30.0, abs=1.0)


def test_no_switch_during_the_start_up_grace():
    b = Bench(startup_grace_ms=1000.0)
    b.alive[A] = False         # the primary never speaks
    steps = b.run(1_100)
    assert steps == [999]      # the first cycle at t >= 1 s (step 999 goes out at t = 1000 ms)


def test_a_stall_of_the_plant_itself_is_not_the_lanes_silence():
    """The whole machine stops for 80 ms (plant and lanes): the plant's awake time grows by 5 ms only."""
    b = Bench()
    b.run(2_000)
    b.alive[A] = b.alive[B] = False
    assert b.run(80, plant_ran=False) == []
    b.alive[A] = b.alive[B] = True
    assert b.run(1_000) == [] and b.arb.active == A


def test_a_machine_stall_that_the_plant_leaves_first_still_needs_switch_ms_of_the_plants_time():
    b = Bench()
    b.run(2_000)
    b.alive[A] = b.alive[B] = False
    b.run(100, plant_ran=False)        # counts 5 ms
    b.alive[B] = True                  # the standby is back at once, the primary 20 ms later
    assert b.run(20) == []
    b.alive[A] = True
    assert b.run(1_000) == []
    # ... and had it not come back, the standby takes over after 30 ms of the plant's awake time
    b.alive[A] = False
    steps = b.run(100)
    assert len(steps) == 1 and b.arb.switches[0]["awake_silence_ms"] > 30.0


def test_a_standby_that_is_not_fresh_does_not_take_over_and_the_reason_is_counted():
    b = Bench()
    b.run(2_000)
    b.alive[B] = False
    b.run(100)                 # the standby died first
    b.alive[A] = False
    b.run(200)                 # then the primary: no standby to switch to
    assert b.arb.active == A and b.arb.summary()["silences_not_covered"] == {"not_fresh": 1}


def test_a_standby_in_safe_mode_waits_until_it_is_healthy_again():
    b = Bench()
    b.run(2_000)
    b.arb.mode(B, True)
    b.alive[A] = False
    assert b.run(200) == []
    assert b.arb.summary()["silences_not_covered"] == {"unhealthy": 1}
    b.arb.mode(B, False)
    assert len(b.run(2)) == 1 and b.arb.active == B


def test_a_standby_whose_last_sync_is_too_old_for_the_primarys_state_does_not_take_over():
    b = Bench(sync_window_steps=1000)
    b.sync[B] = 0              # synced at step 0 only (it came back from a stop, say)
    b.run(2_000)
    b.alive[A] = False
    assert b.run(200) == [] and b.arb.why_not(B, b.t) == "not_synced"
    b.sync[B] = b.k - 50       # a sync after the primary's last command would be impossible; within the window is fine
    b.run(20)
    assert b.arb.active == B


def test_a_standby_that_never_synced_may_take_over_lockstep_or_start_up():
    b = Bench()
    b.run(2_000)
    assert b.arb.sync_step[B] == NO_SYNC
    b.alive[A] = False
    assert len(b.run(100)) == 1


def test_a_standby_that_has_just_appeared_must_be_steady_first():
    b = Bench(steady_ms=500.0)
    b.alive[B] = False
    b.run(2_000)
    b.alive[B] = True          # status from t = 2 s on
    b.run(100)
    b.alive[A] = False
    steps = b.run(600)
    assert len(steps) == 1 and steps[0] >= 2_000 + 500 and b.arb.summary()["silences_not_covered"] == {"not_steady": 1}


def test_a_standby_that_does_not_run_samples_the_primary_missed_is_not_in_step():
    b = Bench()
    b.run(2_000)
    b.runs[B] = False          # it reports, but a step from before the primary's last command
    b.alive[A] = False
    assert b.run(200) == [] and b.arb.why_not(B, b.t) == "not_in_step"
    b.runs[B] = True
    assert len(b.run(25)) == 1


def test_commands_of_the_lane_that_is_not_active_are_refused_and_counted():
    arb = LaneArbiter(2)
    arb.arm(0)
    assert arb.command(A, 1 * MS, 1) and not arb.command(B, 1 * MS, 1)
    assert arb.refused == [0, 1] and arb.applied == [1, 0] and arb.last_heard_ns[B] == 1 * MS


def test_switch_overs_have_hysteresis_and_the_new_lane_is_never_refused():
    """A is deposed, comes back at once (fresh status), and B falls silent right after taking over:
    the vehicle goes back to A only once A has been steady for steady_ms after its deposal."""
    b = Bench(steady_ms=500.0)
    b.run(2_000)
    b.alive[A] = False
    (first,) = b.run(100)
    b.alive[A] = True          # A speaks again: it is the standby now (its commands would be refused)
    b.run(5)
    b.alive[B] = False         # and the new lane dies
    steps = b.run(1_000)
    assert len(steps) == 1
    assert steps[0] - first >= 500
    assert b.arb.active == A and [s["to"] for s in b.arb.switches] == ["B", "A"]
    assert b.arb.refused[B] == 0 and b.refused_after == []


def test_a_dead_deposed_lane_never_gets_the_vehicle_back():
    b = Bench()
    b.run(2_000)
    b.alive[A] = False
    b.run(100)
    assert b.arb.active == B
    b.alive[B] = False         # both dead now
    assert b.run(5_000) == [] and b.arb.active == B and b.arb.n_switches == 1


def test_updates_every_5_ms_lockstep_resends_switch_after_switch_ms():
    """Lockstep: the plant waits for step k's command and arbitrates at each resend (5 ms)."""
    arb = LaneArbiter(2, switch_ms=30.0)
    arb.arm(0)
    t = 0
    for k in range(2_000):            # 2 s of steps answered at once by A; B's status answers each step's resend
        t += MS
        arb.awake(t)
        arb.command(A, t, k)
        if k % 20 == 0:
            arb.status(B, t, k)
    k = 2_000
    switched_at = None
    for r in range(1, 20):            # A never answers step k; B's status after each resend says it ran k
        t += 5 * MS
        arb.status(B, t, k)
        if arb.update(t, k):
            switched_at = r
            break
    assert switched_at == 7 and arb.active == B    # 35 ms > 30 ms


def test_the_summary_measures_the_active_lanes_command_gaps():
    b = Bench()
    b.run(2_000)
    b.alive[A] = False
    b.run(12)                  # one gap of 13 ms
    b.alive[A] = True
    b.run(1_000)
    g = b.arb.summary()["command_gaps_ms"]
    assert g["max"] == pytest.approx(13.0) and g[">=10 ms"] == 1 and g[">=20 ms"] == 0 and g["p50"] <= 1.5
    assert b.arb.summary()["max_command_gap_ms"]["A"] == pytest.approx(13.0)
