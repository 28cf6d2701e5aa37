"""Breakage in the discrete population balance: the terms against a plain loop, their
Jacobian against finite differences, and two exact solutions (random scission of chains,
doublets broken by hits)."""

import numpy as np
import pytest

from smolagg.pbe import PBESystem, solve_pbe
from smolagg.pbe.breakage import (
    Breakage,
    breakage_rhs_reference,
    breakage_terms_reference,
    collision_breakage_matrix,
    fragment_weights,
)


def _random_case(n=12, seed=3):
    rng = np.random.default_rng(seed)
    k = rng.uniform(0.5, 2.0, (n, n))
    k = 0.5 * (k + k.T)
    b = collision_breakage_matrix(rng.uniform(0.1, 1.0, (n, n)), 0.4)
    u = rng.uniform(0.01, 1.0, n)
    return k, b, u


@pytest.mark.numba
def test_compiled_breakage_loop_against_its_numpy_twin():
    from smolagg.pbe.numba_kernels import breakage_apply

    _, b, u = _random_case(n=17)
    scaled = Breakage(b, 0.3).scaled(17, 2.0, 0.5)
    v = np.random.default_rng(1).normal(size=17)
    for tangent in (False, True):
        out = np.full(17, 0.25)  # the loop adds to what is there
        breakage_apply(scaled.collision, scaled.bond_rate, scaled.weights, u, v, tangent, out)
        ref = breakage_terms_reference(scaled, u, v if tangent else None)
        np.testing.assert_allclose(out - 0.25, ref, rtol=1e-12, atol=1e-14)


def test_fragments_conserve_mass():
    w = fragment_weights(9)
    for a in range(2, 10):
        assert np.sum(np.arange(1, a) * w[a - 1]) == pytest.approx(a)
    assert w[0] == 0.0


def test_rhs_matches_the_loop_over_breaks():
    k, b, u = _random_case()
    s = 0.3
    system = PBESystem(np.zeros_like(k), u, "drop", Breakage(b, s))
    y = np.append(u / system.n_scale, 0.0)
    out = np.empty(system.n_states)
    system.rhs(y, out)
    # zero coagulation: what remains is the breakage term, in scaled units
    ref = breakage_rhs_reference(b, s, u) / (system.rate_scale * system.n_scale**2)
    np.testing.assert_allclose(out[:-1], ref, rtol=1e-12, atol=1e-14)
    assert out[-1] == pytest.approx(0.0, abs=1e-14)
    assert np.sum(np.arange(1, u.size + 1) * out[:-1]) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("s", [0.0, 0.7])
def test_jacobian_jvp_and_diagonal_against_finite_differences(s):
    k, b, u = _random_case()
    system = PBESystem(k, u, "drop", Breakage(b, s))
    y = np.append(u / system.n_scale, 0.02)
    m = system.n_states
    jac = np.empty((m, m))
    system.jacobian(y, jac)
    fd = np.empty((m, m))
    f0, f1 = np.empty(m), np.empty(m)
    h = 1e-7
    for c in range(m):
        yp, ym = y.copy(), y.copy()
        yp[c] += h
        ym[c] -= h
        system.rhs(yp, f1)
        system.rhs(ym, f0)
        fd[:, c] = (f1 - f0) / (2 * h)
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-8)
    v = np.random.default_rng(0).normal(size=m)
    jv = np.empty(m)
    system.jvp(y, v, jv)
    np.testing.assert_allclose(jv, jac @ v, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(system.jacobian_diagonal(y), np.diag(jac), rtol=1e-10, atol=1e-12)


def test_random_scission_of_chains():
    """Bonds of M-chains failing independently at S: a bond survives with p = exp(−St), and
    n(i) = n_M(0)[2p^{i−1}(1−p) + (M−i−1)p^{i−1}(1−p)²] for i < M, n(M) = n_M(0) p^{M−1}."""
    m, s, n_m0 = 8, 0.6, 2.0
    start = np.zeros(m)
    start[-1] = n_m0
    t = np.array([0.5, 1.0, 3.0])
    res = solve_pbe(
        np.zeros((m, m)),
        None,
        t,
        n_init=start,
        breakage=Breakage(bond_rate=s),
        rtol=1e-10,
        atol=1e-14,
    )
    for row, tt in zip(res.n, t, strict=True):
        p = np.exp(-s * tt)
        i = np.arange(1, m)
        exact = n_m0 * (2 * p ** (i - 1) * (1 - p) + (m - i - 1) * p ** (i - 1) * (1 - p) ** 2)
        np.testing.assert_allclose(row[:-1], exact, rtol=1e-6)
        assert row[-1] == pytest.approx(n_m0 * p ** (m - 1), rel=1e-6)


def test_doublets_broken_by_hits():
    """No coagulation, doublets broken by every hit at b: with M = n1 + 2 n2,
    dn2/dt = −b n2 (M − n2), so n2 = M n2(0) e^{−bMt} / (M − n2(0) + n2(0) e^{−bMt})."""
    b, n20 = 0.8, 1.5
    start = np.array([0.0, n20])
    mass = 2 * n20
    t = np.array([0.1, 0.4, 2.0])
    res = solve_pbe(
        np.zeros((2, 2)),
        None,
        t,
        n_init=start,
        breakage=Breakage(collision_breakage_matrix(np.ones((2, 2)), b)),
        rtol=1e-10,
        atol=1e-14,
    )
    e = np.exp(-b * mass * t)
    exact = mass * n20 * e / (mass - n20 + n20 * e)
    np.testing.assert_allclose(res.n[:, 1], exact, rtol=1e-7)
    np.testing.assert_allclose(res.n[:, 0] + 2 * res.n[:, 1], mass, rtol=1e-9)


def test_breakage_slows_growth_and_keeps_mass():
    n = 30
    k = np.ones((n, n))
    t = np.array([1.0, 5.0])
    plain = solve_pbe(k, 1.0, t)
    broken = solve_pbe(k, 1.0, t, breakage=Breakage(collision_breakage_matrix(k, 0.5)))
    assert broken.n[-1].sum() > plain.n[-1].sum()  # fewer, larger agglomerates without it
    mass = broken.n @ np.arange(1, n + 1) + broken.truncation_loss
    np.testing.assert_allclose(mass, 1.0, rtol=1e-6)


def test_bad_breakage_input():
    with pytest.raises(ValueError, match="efficiency"):
        collision_breakage_matrix(np.ones((3, 3)), 1.5)
    with pytest.raises(ValueError, match="bond_rate"):
        Breakage(bond_rate=-1.0)
    with pytest.raises(ValueError, match="collision"):
        Breakage(collision=-np.ones((3, 3)))
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        solve_pbe(np.ones((4, 4)), 1.0, [1.0], breakage=Breakage(np.ones((3, 3))))
    with pytest.raises(ValueError, match="drop"):
        solve_pbe(
            np.ones((4, 4)), 1.0, [1.0], truncation="retain", breakage=Breakage(bond_rate=1.0)
        )
