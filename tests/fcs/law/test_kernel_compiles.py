"""No kernel compiles at run time: every signature is compiled (or loaded) at start-up, none at a call.

A call with a new type (an int array, a float32 buffer, a changed signature) would make numba compile
on the spot: seconds inside a 1 kHz loop. Every entry point declares its signatures
(fcs.law.kernels.jit.KernelSet.kernel): numba compiles or loads them at import and then compiles no
other, so a new type is a TypeError at once, in the tests, never a compile in a run (scalars convert:
an int where a float is declared is fine). CompileWatch counts numba's compilations: a run of every
configuration after the warm-up must have none (a kernel added without signatures would compile at
its first call, in the loop). The second test shows both at work.
"""
import importlib.util
import sys
import textwrap

import numpy as np
import pytest

from fcs.law.kernels.jit import CompileWatch, KernelSet, source_digest
from fcs.law.kernels.kset import LAW
from kernel_modes import with_kernels
from sim_bridge.plant.kernels.kset import PLANT
from sim_bridge.tools.inprocess_loop import run_inprocess

CONFIGURATIONS = [("real-step", {}), ("real-descend", {"sensors": {"suite": "air-data+ins"}}), ("fig6", {}),
                  ("fig6", {"fcs": {"estimator": "smo-model"}}), ("fig2", {"fcs": {"guidance": {"law": "feedforward"}}}),
                  ("fig4", {"plant_substeps": 2, "actuators": {"elevator_limit_deg": 5.0}})]


def test_no_kernel_compiles_during_runs_of_every_configuration():
    LAW.warm_up()
    PLANT.warm_up()
    with CompileWatch() as watch:
        for name, tables in CONFIGURATIONS:
            r = run_inprocess(with_kernels(name, duration_s=0.5, **tables))
            assert r.steps_run == 500
    assert watch.compiles == []
    assert LAW.unexpected_signatures() == [] and PLANT.unexpected_signatures() == []


def test_a_new_type_is_refused_and_a_compile_is_seen(tmp_path):
    """A throwaway kernel set: a float32 argument where float64 was declared is refused (TypeError, no
    compile); a function without declared signatures compiles at its first call, and the watch sees it
    (so the test above can fail)."""
    pkg = tmp_path / "kpkg"
    pkg.mkdir()
    (pkg / "k.py").write_text(textwrap.dedent('''
        from pathlib import Path
        from numba import float64
        from fcs.law.kernels.jit import KernelSet
        SET = KernelSet("test", Path(__file__).parent, ())

        @SET.kernel(float64(float64[::1]))
        def total(a):
            s = 0.0
            for v in a:
                s += v
            return s

        lazy = SET.helper(lambda a: a[0] + 1.0)    # no signatures: compiles at its first call
    '''))
    spec = importlib.util.spec_from_file_location("kpkg_k", pkg / "k.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["kpkg_k"] = mod
    try:
        spec.loader.exec_module(mod)
        assert mod.total(np.ones(3)) == 3.0
        assert mod.SET.unexpected_signatures() == []
        with CompileWatch() as watch:
            with pytest.raises(TypeError, match="No matching definition"):
                mod.total(np.ones(3, dtype=np.float32))
            assert mod.total(np.ones(3)) == 3.0
        assert watch.compiles == [] and mod.SET.unexpected_signatures() == []
        with CompileWatch() as watch:
            assert mod.lazy(np.ones(2)) == 2.0
        assert watch.compiles == ["<lambda>"]
    finally:
        del sys.modules["kpkg_k"]


def test_an_edit_anywhere_in_a_kernel_package_moves_its_cache(tmp_path):
    """numba keys a cached function on its own file: a changed helper in another file would leave its
    callers stale. The set's cache folder is named by the digest of every file of the package."""
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    before = source_digest(tmp_path)
    (tmp_path / "b.py").write_text("y = 3\n")
    assert source_digest(tmp_path) != before
    s = KernelSet("t", tmp_path, ())
    assert s.cache_dir.name == source_digest(tmp_path)
    outside = tmp_path.parent / f"{tmp_path.name}-signals.py"     # a source outside the package it compiles in
    outside.write_text("order = 1\n")
    with_extra = source_digest(tmp_path, (outside,))
    outside.write_text("order = 2\n")
    assert source_digest(tmp_path, (outside,)) != with_extra


@pytest.mark.parametrize("kset", [LAW, PLANT], ids=["law", "plant"])
def test_the_kernels_are_cached_under_their_sources_digest(kset):
    kset.warm_up()
    assert kset.cache_dir.name == kset.digest
    assert any(kset.cache_dir.rglob("*.nbi")), "no index of cached kernels"
