"""One closed-loop run of `hsv compare-observers`, with the estimator's own calls timed.

The loop is the in-process runner's (sim_bridge.tools.inprocess_loop.run_inprocess), with the flight computer's
estimator wrapped in `TimedEstimator`, which times each `output` + `advance` pair (the loop-rate
part; with the compiled kernels, whose estimator runs inside the cycle's one compiled call, the whole
cycle) and, for the UKF, the `correct` slow task (run by the runner right after the control step, as
the fcs executive schedules it) separately. For the UKF it also
collects the NEES of (gamma, alpha) after each correction (filterpy.stats.NEES; about 2 when the
filter is consistent). Returns a plain dict (picklable for the process pool).
"""
from __future__ import annotations

import time
import tomllib

import numpy as np
from filterpy.stats import NEES
from tomli_w import dumps

from sim_bridge.tools.metrics import ESTIMATE_FROM_S, compute_metrics
from sim_bridge.tools.inprocess_loop import run_inprocess
from sim_bridge.tools.scenario import Scenario, scenario_data, scenario_from_dict

# Compared rows: label -> (estimator, sensor suite). Truth needs gamma and alpha measured.
ROWS = {
    "truth": ("truth", "full"),
    "smo-model": ("smo-model", "air-data"),
    "smo-nn": ("smo-nn", "air-data"),
    "ukf": ("ukf", "air-data"),
    "ukf+ins": ("ukf", "air-data+ins"),
}
PLOT_DECIMATION = 10  # keep every 10th sample (100 Hz) of the histories returned for the plots


def scenario_tables(scenario: str, plant_preset: str, row: str, sensors: str,
                    duration_s: float | None = None, seed: int = 1) -> dict:
    """The scenario tables (as a TOML file would hold them) of one comparison run: built-in `scenario`
    with the plant, estimator row and sensor preset of that run. The flight computer's sensor datasheet
    follows the sensor preset (fcs.law.mission), and the UKF's tuning follows the datasheet inside the
    law (fcs.law.estimation.ukf_tuning), as in every other mode."""
    if row not in ROWS:
        raise ValueError(f"unknown comparison row {row!r}; known: {', '.join(ROWS)}")
    estimator, suite = ROWS[row]
    fcs: dict = {"estimator": estimator}
    _, data = scenario_data(scenario, fcs=fcs, plant={"preset": plant_preset},
                            sensors={"suite": suite, "preset": sensors, "seed": seed}, duration_s=duration_s)
    return tomllib.loads(dumps(data))   # exactly what its TOML file reads back


def build_scenario(scenario: str, plant_preset: str, row: str, sensors: str,
                   duration_s: float | None = None, seed: int = 1) -> Scenario:
    """The checked scenario of one comparison run (see scenario_tables)."""
    return scenario_from_dict(scenario_tables(scenario, plant_preset, row, sensors, duration_s, seed))


class TimedEstimator:
    """Wraps a flight-computer estimator (fcs.law.estimation.estimator.Estimator); times its calls into
    preallocated arrays [ns]: each output + advance pair (the loop-rate part) and each slow-task correct."""

    def __init__(self, inner, n_steps: int) -> None:
        self.inner = inner
        self.name = inner.name
        self.required_valid = inner.required_valid
        self.correct_rate_hz = inner.correct_rate_hz
        self.is_ukf = inner.correct_rate_hz > 0
        self.loop_ns = np.zeros(n_steps, dtype=np.int64)
        self.correct_ns = np.zeros(n_steps, dtype=np.int64)
        self.n_loop = self.n_correct = 0
        self.corrected = False
        self._out_ns = 0

    frozen = property(lambda self: self.inner.frozen, lambda self, v: setattr(self.inner, "frozen", v))
    whole_cycle = False      # True: loop_ns times the compiled flight computer's whole cycle (one call)

    def time_cycles_of(self, fc) -> None:
        """A compiled flight computer runs its estimator inside the cycle's one compiled call: time that call
        (fc.step) instead of output + advance."""
        step = fc.step
        clock = time.perf_counter_ns

        def timed_step(s, tick):
            t0 = clock()
            cmd = step(s, tick)
            if self.n_loop < len(self.loop_ns):
                self.loop_ns[self.n_loop] = clock() - t0
                self.n_loop += 1
            return cmd
        fc.step = timed_step
        self.whole_cycle = True
    correction_due = property(lambda self: self.inner.correction_due)

    def reset(self, s) -> None:
        self.inner.reset(s)

    def reseed(self, s) -> None:
        self.inner.reseed(s)

    def state(self) -> dict:
        return self.inner.state()

    def set_state(self, d: dict) -> None:
        self.inner.set_state(d)

    def take_reset_event(self) -> bool:
        return self.inner.take_reset_event()

    def networks(self) -> dict:
        return self.inner.networks()

    def sync(self, n: int, dt_s: float) -> None:
        self.inner.sync(n, dt_s)

    def output(self, s, est, lag: int = 0) -> None:
        t0 = time.perf_counter_ns()
        self.inner.output(s, est, lag)
        self._out_ns = time.perf_counter_ns() - t0

    def advance(self, s, elevator_rad: float, throttle: float, dt_s: float, lag: int = 0, fresh: bool = True) -> None:
        t0 = time.perf_counter_ns()
        self.inner.advance(s, elevator_rad, throttle, dt_s, lag, fresh)
        t1 = time.perf_counter_ns()
        if self.n_loop < len(self.loop_ns):
            self.loop_ns[self.n_loop] = self._out_ns + (t1 - t0)
            self.n_loop += 1

    def correct(self, tick: int) -> bool:
        """The UKF's slow task, timed (the executive runs it after the control task)."""
        t0 = time.perf_counter_ns()
        done = self.inner.correct(tick)
        if self.n_correct < len(self.correct_ns):
            self.correct_ns[self.n_correct] = time.perf_counter_ns() - t0
            self.n_correct += 1
        self.corrected = True
        return done


def _us_stats(ns: np.ndarray) -> dict:
    if len(ns) == 0:
        return {"median_us": None, "p99_us": None, "calls": 0}
    return {"median_us": round(float(np.median(ns)) / 1e3, 2),
            "p99_us": round(float(np.percentile(ns, 99)) / 1e3, 2), "calls": int(len(ns))}


def _estimate_errors(hist: dict) -> dict:
    """RMSE and worst |error| of gamma and alpha [deg] over t >= ESTIMATE_FROM_S (all rows, truth too)."""
    sel = hist["t_s"] >= ESTIMATE_FROM_S
    out = {}
    for name in ("gamma", "alpha"):
        err = hist[f"{name}_rad"][sel] - hist[f"{name}_est_rad"][sel]
        ok = np.isfinite(err)
        if not np.any(ok):
            out[f"{name}_rmse_deg"] = out[f"{name}_max_err_deg"] = None
            continue
        e = np.degrees(err[ok])
        out[f"{name}_rmse_deg"] = float(np.sqrt(np.mean(e ** 2)))
        out[f"{name}_max_err_deg"] = float(np.max(np.abs(e)))
    return out


def run_timed(sc: Scenario, row: str = "") -> dict:
    """Fly `sc` with the estimator timed; metrics, timing, NEES and a decimated history for plots."""
    n = sc.n_steps
    holder: dict = {}

    def wrap(estimator):
        timed = holder["timed"] = TimedEstimator(estimator, n)
        fc = getattr(estimator, "owner", None)   # a compiled flight computer: its estimator is in the cycle's call
        if fc is not None:
            timed.time_cycles_of(fc)
        return timed

    nees: list[float] = []

    def after_step(k: int, plant, fc) -> None:
        timed = holder["timed"]
        if timed.corrected:
            timed.corrected = False
            if k * sc.dt_s >= ESTIMATE_FROM_S:
                x = plant.integ.x   # the plant at k + 1, the time of the filter's posterior
                ukf = timed.inner.ukf
                nees.append(NEES(np.array([[x[2], x[3]]]), ukf.x[2:4].reshape(1, 2), [ukf.P[2:4, 2:4]])[0])

    r = run_inprocess(sc, wrap_estimator=wrap, after_step=after_step)
    timed = holder["timed"]
    ukf = timed.inner if timed.is_ukf else None
    h = r.history
    m = compute_metrics(h, sc, "inprocess", r.diverged, r.divergence_reason)
    m.update(_estimate_errors(h))
    m["row"] = row
    m["sensor_suite"] = sc.sensor_suite
    m["diverged_at_s"] = round(r.steps_run * sc.dt_s, 3) if r.diverged else None
    m["wall_s"] = round(r.wall_s, 2)
    m["estimator_loop"] = _us_stats(timed.loop_ns[: timed.n_loop])
    m["estimator_loop_is_whole_cycle"] = timed.whole_cycle   # compiled kernels: the law's cycle, one call
    m["kernels"] = sc.fcs.kernels
    m["estimator_correct"] = _us_stats(timed.correct_ns[: timed.n_correct]) if ukf is not None else None
    m["input_rejects"] = r.extra["input_rejects"]
    if ukf is not None:
        m["ukf_nees_gamma_alpha_mean"] = float(np.mean(nees)) if nees else None
        m["ukf_covariance_resets"] = ukf.covariance_resets
        m["ukf_input_rejects"] = list(ukf.input_rejects)
        m["ukf_correct_rate_hz"] = ukf.correct_rate_hz
    keep = ("t_s", "h_ft", "h_cmd_ft", "h_filt_ft", "V_fps", "V_cmd_fps", "V_filt_fps", "gamma_rad",
            "gamma_est_rad", "alpha_rad", "alpha_est_rad", "elevator_rad")
    m["_plot"] = {key: h[key][::PLOT_DECIMATION].copy() for key in keep}
    return m
