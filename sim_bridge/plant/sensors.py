"""Sensor models between plant truth and the sensor message (what the flight computer measures).

Per channel (V, h, gamma, alpha, q and the INS pitch attitude theta = alpha + gamma):
    measured(k) = quantise(truth(k - delay_samples) + bias + noise_sigma * n(k))
with n(k) standard normal white noise from a seeded numpy Generator (same seed -> same samples;
every channel draws every sample, so changing one channel's figures never shifts another channel's
noise), a constant bias, a mid-tread quantiser of step `quantum` (0 = none) and a pure delay in
samples held in a preallocated ring. Before the ring has filled, it holds the first truth sample
(the sensors are powered up and settled at the initial condition). Which channels reach the flight
computer is the suite's business (plant_sim.SUITES); the model computes all six.

Presets:
  - `ideal`: the paper's assumption (default for fig2-fig7): no model at all, truth is measured.
  - `realistic`: typical HIL figures of the sensors a Mach 15 vehicle would carry; each figure and its
    reason is on the REALISTIC definition below.
Units: the channel's own (ft/s, ft, rad, rad/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from sim_bridge.plant.model import IX_ALPHA, IX_GAMMA, IX_H, IX_Q, IX_V

CHANNELS = ("V_fps", "h_ft", "gamma_rad", "alpha_rad", "q_radps", "theta_rad")
N_CHANNELS = len(CHANNELS)
IC_V, IC_H, IC_GAMMA, IC_ALPHA, IC_Q, IC_THETA = range(N_CHANNELS)
MAX_DELAY_SAMPLES = 10_000
NOISE_BLOCK_SAMPLES = 1024


@dataclass(frozen=True)
class ChannelSpec:
    """One sensor channel, in the channel's unit: 1-sigma white noise, constant bias, quantisation
    step (LSB; 0 = not quantised) and pure delay [samples of the sensor model's step]."""

    noise_sigma: float = 0.0
    bias: float = 0.0
    quantum: float = 0.0
    delay_samples: int = 0

    def check(self, name: str) -> None:
        for key in ("noise_sigma", "bias", "quantum"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"sensor {name}.{key} must be a finite number, got {v!r}")
        if self.noise_sigma < 0 or self.quantum < 0:
            raise ValueError(f"sensor {name}: noise_sigma and quantum must be >= 0")
        d = self.delay_samples
        if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= MAX_DELAY_SAMPLES:
            raise ValueError(f"sensor {name}.delay_samples must be an integer in 0..{MAX_DELAY_SAMPLES}, got {d!r}")


@dataclass(frozen=True)
class SensorSpec:
    """The six channels, in CHANNELS order."""

    V_fps: ChannelSpec = ChannelSpec()
    h_ft: ChannelSpec = ChannelSpec()
    gamma_rad: ChannelSpec = ChannelSpec()
    alpha_rad: ChannelSpec = ChannelSpec()
    q_radps: ChannelSpec = ChannelSpec()
    theta_rad: ChannelSpec = ChannelSpec()

    def channels(self) -> tuple[ChannelSpec, ...]:
        return tuple(getattr(self, f.name) for f in fields(self))

    def check(self) -> None:
        for name, ch in zip(CHANNELS, self.channels()):
            ch.check(name)


_DEG = math.pi / 180.0

# Typical HIL figures at 1 kHz (delays in 1 ms samples); the reason for each is beside it.
REALISTIC = SensorSpec(
    # Air-data true airspeed (flush air-data system blended with the INS, as a Mach 15 vehicle has no
    # pitot probe): 0.3 ft/s (0.1 m/s) white noise, 1 ft/s calibration bias (0.007 %), 0.05 ft/s LSB,
    # 20 ms pneumatic lag + air-data computer latency.
    V_fps=ChannelSpec(noise_sigma=0.3, bias=1.0, quantum=0.05, delay_samples=20),
    # GPS-aided inertial altitude (radar altimeters do not reach 110,000 ft): 2 ft (0.6 m) noise after
    # INS smoothing, 5 ft (1.5 m) vertical bias, 0.1 ft LSB, 20 ms navigation-solution latency.
    h_ft=ChannelSpec(noise_sigma=2.0, bias=5.0, quantum=0.1, delay_samples=20),
    # INS flight-path angle from the GPS-aided velocity vector: vertical-speed noise 0.05 m/s over
    # 4590 m/s gives 1e-5 rad; 2e-5 rad bias; 1e-6 rad LSB; 5 ms (navigation computer at 200 Hz).
    gamma_rad=ChannelSpec(noise_sigma=1.0e-5, bias=2.0e-5, quantum=1.0e-6, delay_samples=5),
    # Flush air-data angle of attack: about 0.1 deg noise and 0.2 deg bias (X-43A-class FADS reached
    # about 0.5 deg worst case), 1e-4 rad LSB, 20 ms pneumatic lag.
    alpha_rad=ChannelSpec(noise_sigma=0.1 * _DEG, bias=0.2 * _DEG, quantum=1.0e-4, delay_samples=20),
    # Tactical-grade rate gyro: angle random walk 0.15 deg/sqrt(h) gives 0.079 deg/s (1.4e-3 rad/s) at
    # 1 kHz; residual turn-on bias 10 deg/h (4.8e-5 rad/s); 1e-4 rad/s LSB (16 bit over +-190 deg/s);
    # 2 ms anti-aliasing filter group delay.
    q_radps=ChannelSpec(noise_sigma=1.4e-3, bias=4.8e-5, quantum=1.0e-4, delay_samples=2),
    # Tactical-grade GPS-aided INS pitch attitude: 0.01 deg noise, 0.05 deg bias (its attitude
    # accuracy), 1e-5 rad LSB, 5 ms (navigation computer at 200 Hz).
    theta_rad=ChannelSpec(noise_sigma=0.01 * _DEG, bias=0.05 * _DEG, quantum=1.0e-5, delay_samples=5),
)

PRESETS: dict[str, SensorSpec] = {"realistic": REALISTIC}
PRESET_NAMES = ("ideal", *PRESETS)


class SensorModel:
    """Noise, bias, quantisation and delay on the six channels; `measure(x, step, out)` per sample.

    Deterministic: the k-th new sample of a model built with the same spec and seed is always the
    same. Calling `measure` again for the same `step` repeats the last sample (no new draw).
    Nothing is allocated per sample: the delay rings are preallocated lists, and the noise is drawn
    NOISE_BLOCK_SAMPLES samples at a time into a preallocated array (already scaled and biased).
    """

    def __init__(self, spec: SensorSpec, dt_s: float, seed: int, block_samples: int = NOISE_BLOCK_SAMPLES) -> None:
        spec.check()
        if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"sensor model dt_s must be positive, got {dt_s!r}")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"sensor seed must be a non-negative integer, got {seed!r}")
        if not (isinstance(block_samples, int) and block_samples >= 1):
            raise ValueError(f"block_samples must be a positive integer, got {block_samples!r}")
        self.spec = spec
        self.dt_s = float(dt_s)
        self.seed = seed
        chans = spec.channels()
        self._sigma = np.array([c.noise_sigma for c in chans])
        self._bias = np.array([c.bias for c in chans])
        self._quantum = [float(c.quantum) for c in chans]
        self._delay = [c.delay_samples for c in chans]
        self._ring = [[0.0] * (d + 1) for d in self._delay]
        self._truth = [0.0] * N_CHANNELS
        self.last = [0.0] * N_CHANNELS          # the last measured values, CHANNELS order
        self._rng = np.random.default_rng(seed)
        self._block = block_samples
        self._noise = np.empty((block_samples, N_CHANNELS))
        self._row = block_samples                # forces a draw on the first sample
        self._count = 0                          # samples taken so far
        self._last_step: int | None = None

    @property
    def samples_taken(self) -> int:
        return self._count

    def _draw_block(self) -> None:
        n = self._noise
        self._rng.standard_normal(out=n)
        np.multiply(n, self._sigma, out=n)
        np.add(n, self._bias, out=n)
        self._row = 0

    def measure(self, x, step: int, out) -> None:
        """Fill out.V_fps .. out.theta_rad from plant state x (V, h, gamma, alpha, q, beta, beta_dot)."""
        last = self.last
        if step == self._last_step:
            self._write(out)
            return
        self._last_step = step
        tr = self._truth
        tr[IC_V] = x[IX_V]
        tr[IC_H] = x[IX_H]
        tr[IC_GAMMA] = x[IX_GAMMA]
        tr[IC_ALPHA] = x[IX_ALPHA]
        tr[IC_Q] = x[IX_Q]
        tr[IC_THETA] = x[IX_ALPHA] + x[IX_GAMMA]
        k = self._count
        if k == 0:
            for c in range(N_CHANNELS):
                ring = self._ring[c]
                for j in range(len(ring)):
                    ring[j] = tr[c]
        if self._row >= self._block:
            self._draw_block()
        noise = self._noise
        row = self._row
        for c in range(N_CHANNELS):
            ring = self._ring[c]
            n = len(ring)
            ring[k % n] = tr[c]
            v = ring[(k + 1) % n] + noise[row, c]     # the oldest entry: truth(k - delay)
            qs = self._quantum[c]
            if qs > 0.0:
                v = math.floor(v / qs + 0.5) * qs
            last[c] = v
        self._row = row + 1
        self._count = k + 1
        self._write(out)

    def _write(self, out) -> None:
        last = self.last
        out.V_fps = last[IC_V]
        out.h_ft = last[IC_H]
        out.gamma_rad = last[IC_GAMMA]
        out.alpha_rad = last[IC_ALPHA]
        out.q_radps = last[IC_Q]
        out.theta_rad = last[IC_THETA]


def sensor_spec(preset: str) -> SensorSpec:
    """The figures of a sensor preset other than `ideal` (which has no model)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown sensor preset {preset!r}; known: {', '.join(PRESET_NAMES)}")
    return PRESETS[preset]


def make_sensor_model(preset: str, dt_s: float, seed: int, spec: SensorSpec | None = None):
    """The sensor model of `preset` (None for `ideal`: truth goes straight into the sample).

    `spec` replaces the preset's figures (for tests and users' own sensor sets).
    """
    if spec is not None:
        return SensorModel(spec, dt_s, seed)
    if preset == "ideal":
        return None
    return SensorModel(sensor_spec(preset), dt_s, seed)
