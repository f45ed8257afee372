"""The clock offset estimate (fcs.icd.clock_sync) on synthetic traffic with known clocks: two machines
whose CLOCK_MONOTONIC differ by an offset and run at different rates, links with random one-way delays,
a plant that answers TIMESYNC up to a period late."""
import random

import pytest

from fcs.icd.clock_sync import ClockSync

MS = 1_000_000
US = 1_000


def fly(sync: ClockSync, theta0_ns: int, drift_ppm: float, seconds: float, seed: int = 1,
        slow_exchange_every: int = 0, jump_at_s: float | None = None, jump_ns: int = 0):
    """Feed `sync` a 1 kHz sample stream and a 1 Hz TIMESYNC exchange; own clock = true time.
    theta(t) = peer - own = theta0 + drift * t (+ jump_ns after jump_at_s). Returns theta at the last
    exchange (the estimate's time: it is updated at each exchange)."""
    rng = random.Random(seed)

    def theta(t_ns):
        th = theta0_ns + int(drift_ppm * 1e-6 * t_ns)
        return th + (jump_ns if jump_at_s is not None and t_ns >= jump_at_s * 1e9 else 0)

    def delay():    # 25 us at least, mostly 25-60 us, now and then a slow one of up to 2 ms
        return 25 * US + int(rng.expovariate(1 / (15 * US))) + (rng.randrange(2 * MS) if rng.random() < 0.01 else 0)

    t = 10 * MS
    k = 0
    last_t4 = t
    end = int(seconds * 1e9)
    while t < end:
        sent_own = t + rng.randrange(300 * US)              # the plant wakes late, then stamps and sends
        arrival = sent_own + delay()
        sync.on_sample(sent_own + theta(sent_own), arrival)
        if k % 1000 == 7:
            ts1 = t + 250 * US
            at_peer = ts1 + delay()                          # tc1: the request's arrival, peer's clock
            wait = rng.randrange(MS)                         # the plant answers at its next cycle
            if slow_exchange_every and k // 1000 % slow_exchange_every == 3:
                ts1 -= 3 * MS                                # stamped, then the process was preempted 3 ms
            t4 = at_peer + wait + delay()
            sync.on_exchange(ts1, at_peer + theta(at_peer), t4)
            last_t4 = t4
        t += MS
        k += 1
    return theta(last_t4)


@pytest.mark.parametrize("theta0_s, drift_ppm", [(0.0, 0.0), (3.7, 0.0), (-86_400.0, 0.0), (3.7, 100.0),
                                                 (-12.5, -50.0)])
def test_the_estimate_is_within_its_uncertainty_and_far_within_1_ms(theta0_s, drift_ppm):
    sync = ClockSync()
    true_ns = fly(sync, int(theta0_s * 1e9), drift_ppm, 20.0)
    s = sync.summary()
    err_us = abs(sync.offset_ns - true_ns) / US
    print(f"theta {theta0_s} s drift {drift_ppm} ppm: error {err_us:.1f} us, uncertainty "
          f"{s['offset_uncertainty_us']:.1f} us, drift {s['drift_ppm']} ppm")
    assert err_us <= s["offset_uncertainty_us"] + 1.0     # 1 us: the carried drift's rounding
    assert s["offset_uncertainty_us"] <= 100.0            # the fastest sample and request, not RTT/2
    assert abs(s["drift_ppm"] - drift_ppm) <= 2.0
    assert s["offset_jumps"] == 0 and s["exchanges"] == 20
    down = s["downlink_one_way_us"]
    assert 25.0 - s["offset_uncertainty_us"] <= down["p50"] <= 60.0 + s["offset_uncertainty_us"]


def test_exchanges_slowed_by_a_preempted_sender_do_not_move_the_estimate():
    sync = ClockSync()
    true_ns = fly(sync, int(2e9), 30.0, 20.0, seed=4, slow_exchange_every=4)
    assert abs(sync.offset_ns - true_ns) <= 50 * US
    assert abs(sync.drift_ppm - 30.0) <= 2.0


def test_a_peer_clock_that_jumps_restarts_the_window_and_the_estimate_follows():
    sync = ClockSync()
    true_ns = fly(sync, int(1e9), 0.0, 20.0, jump_at_s=10.0, jump_ns=250 * MS)
    assert sync.offset_jumps == 1
    assert abs(sync.offset_ns - true_ns) <= sync.uncertainty_ns + US


def test_before_any_exchange_the_first_sample_gives_the_offset_to_its_one_way_delay():
    sync = ClockSync()
    changes = []
    sync.on_change = lambda: changes.append(sync.offset_ns)
    sync.on_sample(peer_stamp_ns=5_000 * MS, arrival_ns=1_000 * MS + 40 * US)   # theta = 4 s, delay 40 us
    assert sync.valid and sync.offset_ns == 4_000 * MS - 40 * US and changes == [sync.offset_ns]
    assert sync.summary()["offset_uncertainty_us"] is None      # no interval yet: not claimed
    assert sync.summary()["downlink_one_way_us"]["count"] == 0


def test_a_reply_from_before_the_request_or_without_a_request_time_is_ignored():
    sync = ClockSync()
    sync.on_exchange(ts1_ns=0, tc1_ns=5, t4_ns=10)
    sync.on_exchange(ts1_ns=100, tc1_ns=5, t4_ns=50)
    assert sync.exchanges == 0 and not sync.valid
