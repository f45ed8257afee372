"""UKFEstimator's size (issue 22, the guide's sizes): its health counters, noise constants, last good
measurement and predict inputs are records of their own; the class keeps the filter's state."""
from fcs.law.estimation.ukf import UKFEstimator
from fcs.law.estimation.ukf_records import LastGood, PredictInputs, UKFHealth, UKFNoise
from kernel_modes import with_kernels


def test_the_estimator_keeps_its_counters_and_scratch_in_records():
    est = UKFEstimator(with_kernels("real-step", duration_s=1.0).fcs)
    assert isinstance(est.health, UKFHealth) and isinstance(est.noise, UKFNoise)
    assert isinstance(est.good, LastGood) and isinstance(est._pred, PredictInputs)
    assert len(vars(est)) <= 25, sorted(vars(est))
    assert est.input_rejects is est.health.input_rejects and est.covariance_resets == 0 and est.corrections == 0
