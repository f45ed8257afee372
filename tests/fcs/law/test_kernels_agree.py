"""The compiled law (fcs.law.kernels) against the reference (fcs.law.flight_computer), step by step.

Every built-in scenario (`hsv scenarios`), the variants the built-ins do not reach (the model-form SMO,
the feedforward guidance, the INS pitch, the paper law with known actuator limits, the observer's
alpha rate from q^), and a real-time flight computer's bad time (late and lost samples, missed cycles,
rejected samples, safe mode, a warm restart, a standby takeover): both flight computers get the same
samples at the same ticks (tests/support/law_agreement.py), and every signal of every cycle, every
command and the whole state (FlightComputer.state(), every 500 cycles) must agree.

Two ways, two tolerances, and why:
  - EXACT in both: what does not depend on the RBF networks is the same arithmetic in the same order
    (the kernels are transcriptions; numba without fastmath neither reassociates nor fuses multiply-
    adds, and calls the same libm): the time, the raw commands, the command filters' demands, the
    applied elevator, the counters, safe mode, the cycles elapsed, each command's mode, step and time;
    with an estimator that passes the measured V through (all but the UKF), also the PI's throttle.
  - Cycle by cycle (resync: the compiled one starts every cycle from the reference's state): the rest
    within RTOL_CYCLE = 1e-11 of its largest magnitude over the run. The compiled basis is a product of
    per-dimension Gaussians where the reference evaluates the expanded square with numpy's BLAS
    (fcs.law.kernels.rbf): each basis value differs by a few ulps, and the DSC's 5 ms filters multiply
    that by up to 200 twice within the cycle: measured at most 1e-13 (z3), so 1e-11 leaves a factor of
    100. A transcription error shows at 1e-6 or more. This is the check of every branch.
  - Free running (the compiled one on its own state over the run, still on the reference's samples):
    within RTOL_RUN = 1e-9 of the range over the run: the law is a stable system driven by the same
    samples, so the differences stay at rounding level through the update laws and filters (2e-11
    over 60 s without the UKF). With the UKF, RTOL_RUN_UKF = 1e-7: its compiled correction
    (fcs.law.kernels.ukf_correct) sums the sigma points in its own order where filterpy's BLAS and
    LAPACK choose theirs, which moves the mean by up to 3e-10 of its 1-sigma per correction (V and h
    are 1e4-1e5 in magnitude: tens of ulps), and an estimator whose model takes the law's own elevator
    while the samples answer the reference's (open loop) closes a loop of its own through the DSC, so
    the two means drift apart slowly (3e-9 of the range after 3 s). The model-form SMO's loop is unstable (e-folding 0.13 s: 1e16 in 5 s), so it
    is checked cycle by cycle only, and in closed loop by the paper's figures
    (tests/sim_bridge/tools/test_paper_readme_numbers.py).
"""
import numpy as np
import pytest

from fcs.law.signals import SIGNAL_NAMES
from kernel_modes import with_kernels
from law_agreement import Faults, fly_both
from sim_bridge.plant.scenario import builtin_names

RTOL_CYCLE = 1e-11
RTOL_RUN = 1e-9
RTOL_RUN_UKF = 1e-7    # a whole run with the UKF (the module docstring)
EXACT = ("t_s", "h_cmd_ft", "V_cmd_fps", "h_d_ft", "V_d_fps", "elevator_applied_rad", "safe_mode", "sample_step",
         "cycles_elapsed")
VARIANTS = {
    "fig6-smo-model": ("fig6", {"fcs": {"estimator": "smo-model"}}),
    "fig6-smo-model-nominal": ("fig6", {"fcs": {"estimator": "smo-model"}, "plant": {"preset": "nominal"}}),
    "fig2-feedforward": ("fig2", {"fcs": {"guidance": {"law": "feedforward"}}}),
    "real-step-ins": ("real-step", {"sensors": {"suite": "air-data+ins"}}),
    "fig4-paper-law-limits": ("fig4", {"fcs": {"dsc": {"law": "paper"}}, "actuators": {"preset": "realistic"}}),
    "fig6-smo-q-hat": ("fig6", {"fcs": {"smo": {"alpha_rate_source": "q_hat"}}}),
}
BAD_TIME = Faults(late=0.04, lost=0.01, skip_every=197, reject_every=299, safe_mode=(600, 650),
                  warm_restart_at=900, takeover_at=1200)
SECONDS = 1.5     # the start-up fade (1 s), the command steps' first transients, 75 UKF corrections
LONGER = 3.0      # the slow tests' (`make test`, not `make test-fast`)


def check_agreement(sc, faults=None, state_every=500, resync=True, rtol=None):
    """Fly both (law_agreement.fly_both) and check every signal, command, state entry and counter."""
    rtol = rtol or (RTOL_CYCLE if resync else RTOL_RUN_UKF if sc.fcs.estimator == "ukf" else RTOL_RUN)
    r = fly_both(sc, faults, state_every, resync)
    exact = set(EXACT) | ({"throttle"} if sc.fcs.estimator != "ukf" else set())
    ran = ~np.isnan(r.sig_ref[:, 0])
    assert np.array_equal(ran, ~np.isnan(r.sig_cmp[:, 0])), "the two ran different cycles"
    worst = {}
    for i, name in enumerate(SIGNAL_NAMES):
        a, b = r.sig_ref[ran, i], r.sig_cmp[ran, i]
        if name in exact:
            assert np.array_equal(a, b), f"{name} differs: it must be the same arithmetic"
        else:
            worst[name] = float(np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-300))
            assert worst[name] <= rtol, f"{name}: {worst[name]:.2e} of its range"
    assert np.array_equal(r.cmd_ref[ran, 2:], r.cmd_cmp[ran, 2:])            # mode, step, t_us
    for j in (0, 1):                                                        # elevator, throttle
        a, b = r.cmd_ref[ran, j], r.cmd_cmp[ran, j]
        assert np.max(np.abs(a - b)) <= rtol * np.max(np.abs(a))
    scale = {}
    for tick, sr, sc_ in r.states:
        assert sr.keys() == sc_.keys(), f"the state dicts differ in layout at tick {tick}"
        for key in sr:
            assert sr[key].shape == sc_[key].shape, key
            scale[key] = max(scale.get(key, 1e-300), float(np.max(np.abs(sr[key]))))
    for tick, sr, sc_ in r.states:      # each entry against its largest magnitude over the run
        for key in sr:
            assert np.all(np.abs(sr[key] - sc_[key]) <= rtol * scale[key]), (tick, key)
    for name, (a, b) in r.counters.items():
        assert a == b, name
    print(sc.name, sc.fcs.estimator, "resync" if resync else "free", "worst relative difference",
          f"{max(worst.values()):.1e}", max(worst, key=worst.get))
    return r


@pytest.mark.parametrize("name", builtin_names())
def test_each_builtin_scenario_agrees_cycle_by_cycle(name):
    check_agreement(with_kernels(name, duration_s=SECONDS))


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_the_variants_agree_cycle_by_cycle(variant):
    name, tables = VARIANTS[variant]
    check_agreement(with_kernels(name, duration_s=LONGER, **tables))


@pytest.mark.parametrize("name, tables", [("fig6", {}), ("real-step", {}), ("fig2", {}),
                                          ("fig6", {"fcs": {"estimator": "smo-model"}})])
def test_a_bad_time_in_real_time_agrees_cycle_by_cycle(name, tables):
    """Late and lost samples, a slip every 197 ticks, a NaN sample every 299, 50 ms of safe mode, a warm
    restart and a standby takeover: every branch of the time base on both sides."""
    r = check_agreement(with_kernels(name, duration_s=SECONDS, **tables), BAD_TIME)
    stale, late = r.counters["stale_cycles"][0], r.counters["late_samples"][0]
    assert stale > 20 and late > 0 and r.counters["input_rejects"][0][0] >= 3


@pytest.mark.slow
@pytest.mark.parametrize("name", builtin_names())
def test_each_builtin_scenario_agrees_running_free(name):
    check_agreement(with_kernels(name, duration_s=LONGER), resync=False)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig6", "real-step"])
def test_a_bad_time_agrees_running_free(name):
    check_agreement(with_kernels(name, duration_s=LONGER), BAD_TIME, resync=False)


@pytest.mark.slow
@pytest.mark.parametrize("name", builtin_names())
def test_each_builtin_scenario_agrees_running_free_over_its_whole_length(name):
    sc = with_kernels(name)
    check_agreement(sc, state_every=5000, resync=False, rtol=RTOL_RUN_UKF if sc.fcs.estimator == "ukf" else None)
