"""The paper's configuration is the reference: fig2-fig7 (in process, 60 s) give the same floats as
before the real-airframe work (issue 11), and the compiled kernels (issue 19) the same floats as when
they were made. tests/sim_bridge/tools/paper_fingerprints.json holds the SHA-256 of each history (the
listed keys, float64 bytes, this platform's byte order): `sha256` of the reference path at 0634e66,
`sha256_compiled` of the compiled kernels. The two paths agree to rounding, not to the bit (the RBF
basis, fcs.law.kernels.rbf), so each has its own; both are platform numerics (numpy's BLAS and exp for
the reference, libm's exp, sin, cos for both). New history keys (e.g. elevator_applied_rad) are not part
of it. Lockstep = in process is tests/sim_bridge/tools/test_lockstep.py."""
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

REF = json.loads((Path(__file__).parent / "paper_fingerprints.json").read_text())
KEY = {"reference": "sha256", "compiled": "sha256_compiled"}


def fingerprint(hist: dict) -> str:
    m = hashlib.sha256()
    for k in REF["keys"]:
        m.update(k.encode())
        m.update(np.ascontiguousarray(hist[k], dtype=np.float64).tobytes())
    return m.hexdigest()


@pytest.mark.slow
@pytest.mark.parametrize("kernels", ["reference", "compiled"])
@pytest.mark.parametrize("name", ["fig2", "fig3", "fig4", "fig5", "fig6", "fig7"])
def test_paper_figures_are_bit_for_bit_those_of_the_reference(paper_run, name, kernels):
    sc, r = paper_run(name, None, kernels)
    assert sc.fcs.kernels == kernels and sc.plant_kernels == kernels
    assert sc.actuators.is_ideal and sc.fcs.actuators.is_ideal and sc.fcs.datasheet.is_ideal
    assert sc.fcs.dsc_law == "paper" and sc.fcs.guidance.law == "paper"
    assert fingerprint(r.history) == REF[KEY[kernels]][name]
