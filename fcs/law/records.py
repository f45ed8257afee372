"""The flight computer's input and output records, in the paper's units (ft, rad, s).

These are the only things that cross between the flight computer and whatever stands in for
the vehicle: the MAVLink edge (`fcs.icd`) fills a `SensorSample` from a datagram and turns an
`ActuatorCommand` into one; the in-process closed loop passes them through the same wire
quantisation (`fcs.icd.wire_units`) over an in-memory link, so both paths see bit-identical numbers.
The law defines them (it depends on nothing else); the ICD and the plant conform to them.

Both records are mutable and preallocated once: the 1 kHz hot path overwrites their fields and
never creates new ones.
"""
from __future__ import annotations

# Bits of SensorSample.valid: which channels the vehicle actually measured this sample.
VALID_V = 1 << 0
VALID_H = 1 << 1
VALID_GAMMA = 1 << 2
VALID_ALPHA = 1 << 3
VALID_Q = 1 << 4
VALID_THETA = 1 << 5
VALID_FULL_STATE = VALID_V | VALID_H | VALID_GAMMA | VALID_ALPHA | VALID_Q | VALID_THETA
VALID_SMO = VALID_V | VALID_H | VALID_Q  # the observer's measurements (section VI)

# Bits of SensorSample.plant_flags: the vehicle's own status (set by the plant, read by the fcs).
PLANT_FAILSAFE_HOLD = 1 << 0  # no valid command for the timeout: holding the last one
PLANT_FAILSAFE_TRIM = 1 << 1  # ... and then commanding trim throttle and elevator
PLANT_LANE_B_ACTIVE = 1 << 2  # the plant applies the commands of lane B (the standby flight computer), not A's
PLANT_END_OF_RUN = 1 << 7     # the run is over (the last samples of a run)

# Bits of ActuatorCommand.mode
MODE_NORMAL = 0
MODE_SAFE = 1  # sensor loss: holding last valid commands, adaptation frozen


class SensorSample:
    """One sensor sample from the vehicle (section III state, paper units).

    step: sample counter of the plant; t_us: plant simulated time of the sample [us];
    stamp_ns: plant monotonic clock when the sample was sent [ns] (echoed back for latency).
    """

    __slots__ = ("step", "t_us", "stamp_ns", "V_fps", "h_ft", "gamma_rad", "alpha_rad",
                 "q_radps", "theta_rad", "elevator_applied_rad", "throttle_applied", "valid", "plant_flags")

    def __init__(self) -> None:
        self.step = 0
        self.t_us = 0
        self.stamp_ns = 0
        self.V_fps = 0.0
        self.h_ft = 0.0
        self.gamma_rad = 0.0
        self.alpha_rad = 0.0
        self.q_radps = 0.0
        self.theta_rad = 0.0
        self.elevator_applied_rad = 0.0  # actuator position feedback: what the vehicle applies now
        self.throttle_applied = 0.0
        self.valid = 0
        self.plant_flags = 0

    def copy_from(self, other: "SensorSample") -> None:
        """All fields of `other` into this record (unrolled: the link's receivers call it per sample)."""
        self.step, self.t_us, self.stamp_ns = other.step, other.t_us, other.stamp_ns
        self.V_fps, self.h_ft, self.gamma_rad = other.V_fps, other.h_ft, other.gamma_rad
        self.alpha_rad, self.q_radps, self.theta_rad = other.alpha_rad, other.q_radps, other.theta_rad
        self.elevator_applied_rad, self.throttle_applied = other.elevator_applied_rad, other.throttle_applied
        self.valid, self.plant_flags = other.valid, other.plant_flags


class ActuatorCommand:
    """One actuator command from the flight computer.

    step is the cycle the command is for (the sensor sample's step when the sample is on time);
    t_us / stamp_ns echo the sensor sample the command was computed from; elevator_rad is the
    elevator deflection deltaE [rad]; throttle is the throttle command beta_c [fraction, trim 0.1762].
    """

    __slots__ = ("step", "t_us", "stamp_ns", "elevator_rad", "throttle", "mode", "flags")

    def __init__(self) -> None:
        self.step = 0
        self.t_us = 0
        self.stamp_ns = 0
        self.elevator_rad = 0.0
        self.throttle = 0.0
        self.mode = MODE_NORMAL
        self.flags = 0

    def copy_from(self, other: "ActuatorCommand") -> None:
        """All fields of `other` into this record (unrolled)."""
        self.step, self.t_us, self.stamp_ns = other.step, other.t_us, other.stamp_ns
        self.elevator_rad, self.throttle = other.elevator_rad, other.throttle
        self.mode, self.flags = other.mode, other.flags
