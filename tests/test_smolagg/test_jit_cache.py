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
