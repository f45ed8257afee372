"""A real peer for the fcs process: the plant side of the protocol, driven by a test."""
import time

from fcs.icd import reasons as R
from fcs.icd.codec import plant_codec
from fcs.icd.endpoint import UdpEndpoint
from fcs.law.records import ActuatorCommand, SensorSample


class FakePlant:
    """A real peer for the fcs process: the plant side of the protocol, driven by the test."""

    def __init__(self, key: bytes) -> None:
        self.ep = UdpEndpoint(0)
        self.enc, self.rx = plant_codec(key)
        self.cmd = ActuatorCommand()

    def wait_hello(self, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            n = self.ep.recv_wait(0.1)
            if n >= 0 and R.is_authentic(self.rx.decode(self.ep.rx_buf, n, self.cmd)):
                self.ep.adopt_source()
                return
        raise AssertionError("the fcs never said hello")

    def exchange(self, s: SensorSample, timeout_s: float = 5.0) -> ActuatorCommand:
        self.ep.send(self.enc.encode_sensor(s))
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            n = self.ep.recv_wait(0.05)
            if n >= 0 and self.rx.decode(self.ep.rx_buf, n, self.cmd) == R.ACCEPTED and self.cmd.step == s.step:
                c = ActuatorCommand()
                c.copy_from(self.cmd)
                return c
        raise AssertionError(f"no command for step {s.step}; plant-side decode counts {R.counts_by_name(self.rx.counts)}")
