"""The paper's configuration is the reference: fig2-fig7 (in process, 60 s) give the same floats as
before the real-airframe work (issue 11), and the compiled kernels (issue 19) the same floats as when
they were made. tests/sim_bridge/tools/paper_fingerprints.json holds the SHA-256 of each history (the
listed keys, float64 bytes) per kernel mode and numeric platform (tests/support/paper_fingerprints.py:
numpy's SIMD level, OpenBLAS's kernel, libc; the same code rounds differently in the last bit on another
CPU). The two kernel modes agree to rounding, not to the bit (the RBF basis, fcs.law.kernels.rbf): that
agreement, on every machine, is tests/fcs/law/test_kernels_agree.py. New history keys (e.g.
elevator_applied_rad) are not part of it. Lockstep = in process is tests/sim_bridge/tools/test_lockstep.py.
"""
import pytest

from paper_fingerprints import FIGURES, fingerprint, load, signature

REF = load()


@pytest.mark.slow
@pytest.mark.parametrize("kernels", ["reference", "compiled"])
@pytest.mark.parametrize("name", FIGURES)
def test_paper_figures_are_bit_for_bit_those_of_the_reference(paper_run, name, kernels):
    sc, r = paper_run(name, None, kernels)
    assert sc.fcs.kernels == kernels and sc.plant_kernels == kernels
    assert sc.actuators.is_ideal and sc.fcs.actuators.is_ideal and sc.fcs.datasheet.is_ideal
    assert sc.fcs.dsc_law == "paper" and sc.fcs.guidance.law == "paper"
    got, sig, known = fingerprint(r.history, REF["keys"]), signature(), REF[kernels]
    if sig in known:
        assert got == known[sig][name], f"{kernels} {name} on {sig}"
    elif got not in {fp[name] for fp in known.values()}:
        pytest.skip(f"no {kernels} fingerprints for this numeric platform ({sig}), and none of the recorded "
                    f"platforms' matches: take them with `python tests/support/paper_fingerprints.py` "
                    f"on a tree known to be right")
