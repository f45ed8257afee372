"""Guidance and control laws of the flight computer (sections IV, VII.a).

Every law block has one shape (python-control's update/output split, as the estimators of
fcs.law.estimation.estimator): `output(...)` is this cycle's output and advances nothing, `advance(...)`
takes the block to the next cycle once the commands are known, `sync(n, ...)` carries it over n missed
cycles. Blocks whose output is their state (the command filters) expose it as attributes.
  - command_filter: the third-order demand filters (VII.a); flight_path: eq (24), stateless;
  - pi_speed: the PI airspeed loop; dsc: the paper's DSC (30)-(50); dsc_limited: the limit-aware DSC;
  - limited_filter: its command filters and the elevator limiter; rbf, rbf_bank: the networks (27).
"""
