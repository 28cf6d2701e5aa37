"""numba's on-disk cache is tied to the sources of both packages, not one file."""

import os

from numba.core import caching

from smolagg import _jit


def test_stamp_changes_with_any_package_file(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "b.py").write_text("y = 2\n")
    s1 = _jit.package_source_stamp((pkg,))
    assert _jit.package_source_stamp((pkg,)) == s1
    (pkg / "b.py").write_text("y = 3\n")
    _jit.package_source_stamp.cache_clear()
    assert _jit.package_source_stamp((pkg,)) != s1


def test_locator_installed_for_package_files_only():
    installed = caching.CacheImpl._locator_classes[0] is _jit.PackageSourceLocator
    assert installed is not bool(os.environ.get("NUMBA_CACHE_DIR"))
    from smolagg import kernels

    f = kernels.accelerative_core
    assert _jit.PackageSourceLocator.from_function(f, f.__code__.co_filename) is not None
    assert _jit.PackageSourceLocator.from_function(f, os.__file__) is None


def test_compile_clock_counts_compilations_once_and_cache_hits_not():
    import numba
    import numpy as np
    import pytest
    from numba.core import config

    if config.DISABLE_JIT:
        pytest.skip("NUMBA_DISABLE_JIT: nothing compiles")

    @numba.njit
    def inner(x):
        return x * 2.0

    @numba.njit
    def outer(x):  # compiling outer compiles inner inside it: counted once, not twice
        return inner(x).sum()

    with _jit.compile_clock() as clock:
        outer(np.ones(3))
    first = clock.seconds
    with _jit.compile_clock() as again:
        outer(np.ones(5))  # same types: already in memory
    assert first > 0.0 and again.seconds == 0.0
    with _jit.compile_clock() as new_type:
        outer(np.ones(3, dtype=np.float32))
    assert 0.0 < new_type.seconds


def test_design_call_reports_its_compile_time_inside_its_run_time():
    from smolagg.design import DesignInputs, design_call

    r = design_call(DesignInputs())
    assert 0.0 <= r.compile_time <= r.run_time
    again = design_call(DesignInputs())
    assert again.compile_time < 0.05 and "compiling" not in again.headline()
