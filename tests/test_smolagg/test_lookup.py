"""Kernel lookup table: exact at nodes and in sizes, stated interpolation error, I/O."""

import numpy as np
import pytest

from smolagg.kernels import ZWWKernel
from smolagg.lookup import KernelTable, LookupAccuracyWarning, scene_at
from smolagg.params import Scene

ST = np.geomspace(1.0, 20.0, 7)
RE = np.geomspace(60.0, 200.0, 4)


@pytest.fixture(scope="module")
def table():
    return KernelTable.build(sizes=8, stokes=ST, re_lambda=RE, theta=0.5)


def direct_ratio(st, re, theta=0.5, n=8):
    sc = scene_at(Scene.paper(), st, re)
    return theta * ZWWKernel.for_scene(sc).matrix(n) / sc.saffman_turner_kernel


def test_scene_at_holds_eps_nu_rp_and_sets_st_re():
    base = Scene.paper()
    sc = scene_at(base, 3.3, 150.0)
    assert sc.stokes == pytest.approx(3.3, rel=1e-12)
    assert sc.turbulence.re_lambda == pytest.approx(150.0, rel=1e-12)
    assert sc.turbulence.dissipation_rate == base.turbulence.dissipation_rate
    assert sc.particles.radius == base.particles.radius
    te = sc.turbulence.eddy_turnover_time / sc.turbulence.u_rms_sq_over_epsilon
    assert te == pytest.approx(7.4 / 7.4667, rel=1e-3)


def test_exact_at_nodes_and_in_sizes(table):
    ii, jj = np.meshgrid(np.arange(1, 9), np.arange(1, 9), indexing="ij")
    for st in (ST[0], ST[3], ST[-1]):
        for re in (RE[0], RE[2], RE[-1]):
            np.testing.assert_allclose(
                table.ratio(ii, jj, st, re), direct_ratio(st, re), rtol=1e-12
            )


def test_stated_interpolation_error_is_what_a_check_finds(table):
    err = table.interpolation_error
    assert 0 < err["rms_relative"] <= err["max_relative"] < 0.2  # a deliberately coarse grid
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(10):
        st = float(np.exp(rng.uniform(np.log(ST[0]), np.log(ST[-1]))))
        re = float(np.exp(rng.uniform(np.log(RE[0]), np.log(RE[-1]))))
        ii, jj = np.meshgrid(np.arange(1, 9), np.arange(1, 9), indexing="ij")
        e = np.abs(table.ratio(ii, jj, st, re) / direct_ratio(st, re) - 1).max()
        worst = max(worst, e)
    assert worst <= 1.5 * err["max_relative"]  # cell centres are the worst case of bilinear


def test_compiled_lookup_matches_numpy(table):
    rng = np.random.default_rng(0)
    n = 500
    i, j = rng.integers(1, 9, n), rng.integers(1, 9, n)
    s = np.exp(rng.uniform(np.log(ST[0]), np.log(ST[-1]), n))
    r = np.exp(rng.uniform(np.log(RE[0]), np.log(RE[-1]), n))
    np.testing.assert_allclose(
        table.ratio(i, j, s, r), table.ratio(i, j, s, r, compiled=False), rtol=1e-14
    )


def test_si_kernel_scales_with_local_dissipation_at_the_tables_rp_over_eta(table):
    base = table.metadata["base_scene"]
    eps, nu = base["dissipation_rate"], base["kinematic_viscosity"]
    # the coarse test grid is above the 2 % accuracy target: every look-up is flagged
    with pytest.warns(LookupAccuracyWarning):
        g = table.kernel(2, 3, 5.0, 100.0)
    with pytest.warns(LookupAccuracyWarning):
        # ε×4 and ν×4^(1/3) keep η = (ν³/ε)^(1/4), so r_p/η: Γ0 ∝ (ε/ν)^(1/2) grows 4^(1/3)
        g4 = table.kernel(
            2, 3, 5.0, 100.0, dissipation_rate=4 * eps, kinematic_viscosity=4 ** (1 / 3) * nu
        )
    assert float(g4 / g) == pytest.approx(4 ** (1 / 3), rel=1e-12)
    g0 = Scene.paper().saffman_turner_kernel
    assert float(g) == pytest.approx(float(table.ratio(2, 3, 5.0, 100.0)) * g0, rel=1e-12)
    # another r_p/η or another particle radius cannot be answered by this table
    with pytest.raises(ValueError, match="r_p/eta"):
        table.kernel(2, 3, 5.0, 100.0, dissipation_rate=4 * eps)
    with pytest.raises(ValueError, match="radius"):
        table.kernel(2, 3, 5.0, 100.0, particle_radius=5e-6)


def test_bad_lookups(table):
    with pytest.raises(ValueError, match="table range"):
        table.ratio(1, 1, 50.0, 100.0)
    with pytest.raises(ValueError, match="integers in"):
        table.ratio(1.5, 1, 5.0, 100.0)
    with pytest.raises(ValueError, match="integers in"):
        table.ratio(9, 1, 5.0, 100.0)
    with pytest.raises(ValueError, match="theta"):
        KernelTable.build(sizes=2, stokes=ST[:2], re_lambda=RE[:2], theta=2.0)


@pytest.mark.parametrize("suffix", [".npz", ".h5"])
def test_save_load_round_trip(table, tmp_path, suffix):
    path = table.save(tmp_path / f"t{suffix}")
    back = KernelTable.load(path)
    assert np.array_equal(back.log_ratio, table.log_ratio)
    assert np.array_equal(back.stokes, table.stokes)
    assert back.metadata["theta"] == 0.5
    assert back.metadata["version"]
    assert back.metadata["kernel"]["g11_model"] == "onishi"
    assert back.interpolation_error == table.interpolation_error
    with pytest.raises(ValueError, match="must end in"):
        table.save(tmp_path / "t.txt")
