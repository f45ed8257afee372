"""The flight computer's recorder (fcs.app.recorder): the packed row of named signals and the whole-row
copy of the law's signal array give the same history, and rows outside the run are ignored."""
import numpy as np

from fcs.app.recorder import FCS_KEYS, FcsRecorder
from fcs.law.signals import FcsSignals


def test_named_signals_and_the_signal_array_record_the_same_history():
    sig = FcsSignals()
    arr = np.zeros(len(FcsSignals.__slots__))
    named, whole = FcsRecorder(6), FcsRecorder(6, arr)
    for k in (0, 1, 2, 4):                      # step 3 missing: a NaN row in both
        for j, name in enumerate(FcsSignals.__slots__):
            v = k * 100 + j + 0.5
            setattr(sig, name, v)
            arr[j] = v
        named.record(k, sig)
        whole.record(k, sig)
    named.record(6, sig)                        # outside the run: ignored
    a, b = named.result(), whole.result()
    assert named.n == whole.n == 5 and set(a) == set(FCS_KEYS)
    for key in FCS_KEYS:
        assert np.array_equal(a[key], b[key], equal_nan=True), key
    assert np.isnan(a["S1"][3]) and a["S1"][4] == 400 + FcsSignals.__slots__.index("S1") + 0.5
    assert named.value(4, "fcs_elevator_rad") == whole.value(4, "fcs_elevator_rad")
