"""Regularised δ kernels: moments, adjointness, conservation, compiled vs numpy twin."""

import math

import numpy as np
import pytest

from dnsdem import interpolation as ip

pytestmark = pytest.mark.numba

KERNELS = ("roma3", "peskin4")
BOX = 2.0 * math.pi


@pytest.mark.parametrize("kernel", KERNELS)
def test_partition_of_unity_and_first_moment(kernel):
    # Σ_j φ(r − j) = 1 and Σ_j (r − j) φ(r − j) = 0 for every offset r (to round-off).
    r = np.linspace(-0.5, 0.5, 101)
    j = np.arange(-3, 4)
    w = ip.kernel_weights(r[:, None] - j[None, :], kernel)
    assert np.max(np.abs(w.sum(axis=1) - 1.0)) < 1e-14
    assert np.max(np.abs(((r[:, None] - j[None, :]) * w).sum(axis=1))) < 1e-14
    # the scalar compiled-able law agrees with the vectorised one
    phi = ip.phi_roma3 if kernel == "roma3" else ip.phi_peskin4
    for x in (0.0, 0.3, 0.5, 0.77, 1.0, 1.49, 1.9, 2.5):
        assert abs(phi(x) - float(ip.kernel_weights(x, kernel))) < 1e-15


@pytest.mark.parametrize("kernel", KERNELS)
def test_interpolation_exact_for_constant_and_linear_fields(kernel, rng):
    n = 12
    pos = rng.uniform(0.0, BOX, (20, 3))
    const = np.ones((3, n, n, n)) * np.array([1.0, -2.0, 0.5])[:, None, None, None]
    out = ip.interpolate(const, pos, kernel=kernel)
    assert np.max(np.abs(out - np.array([1.0, -2.0, 0.5]))) < 1e-13
    # a linear field x (first moment): exact away from the periodic seam
    h = BOX / n
    x = np.arange(n) * h
    lin = np.broadcast_to(x[:, None, None], (n, n, n))[None].copy()
    inner = rng.uniform(3 * h, BOX - 4 * h, (20, 3))
    assert np.max(np.abs(ip.interpolate(lin, inner, kernel=kernel)[:, 0] - inner[:, 0])) < 1e-12


@pytest.mark.parametrize("kernel", KERNELS)
def test_spread_conserves_total_force_and_is_adjoint(kernel, rng):
    n = 10
    h = BOX / n
    pos = rng.uniform(-BOX, 2 * BOX, (50, 3))  # also outside the box: wrapped
    F = rng.standard_normal((50, 3))
    s = ip.spread(F, pos, n, kernel=kernel)
    assert np.max(np.abs(s.sum(axis=(1, 2, 3)) * h**3 - F.sum(axis=0))) < 1e-12
    u = rng.standard_normal((3, n, n, n))
    lhs = h**3 * np.sum(s * u)
    rhs = np.sum(F * ip.interpolate(u, pos, kernel=kernel))
    assert abs(lhs - rhs) < 1e-12 * max(1.0, abs(rhs))


@pytest.mark.parametrize("kernel", KERNELS)
def test_compiled_matches_numpy_reference(kernel, rng):
    n = 8
    pos = rng.uniform(0.0, BOX, (15, 3))
    pos[0] = [0.0, BOX - 1e-12, 0.5 * BOX / n]  # on a node, at the seam, half-way
    u = rng.standard_normal((6, n, n, n))
    a = ip.interpolate(u, pos, kernel=kernel)
    b = ip.interpolate_reference(u, pos, kernel=kernel)
    assert np.max(np.abs(a - b)) < 1e-13
    F = rng.standard_normal((15, 3))
    sa = ip.spread(F, pos, n, kernel=kernel)
    sb = ip.spread_reference(F, pos, n, kernel=kernel)
    assert np.max(np.abs(sa - sb)) / np.max(np.abs(sb)) < 1e-13


def test_spread_accumulates_into_out_and_validates(rng):
    pos = rng.uniform(0.0, BOX, (4, 3))
    F = rng.standard_normal((4, 3))
    out = np.ones((3, 8, 8, 8))
    ip.spread(F, pos, 8, out=out)
    assert np.allclose(out - 1.0, ip.spread(F, pos, 8), rtol=0, atol=1e-13)
    with pytest.raises(ValueError, match="kernel"):
        ip.interpolate(out, pos, kernel="cubic")
    with pytest.raises(ValueError, match="positions"):
        ip.interpolate(out, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="positions must be finite"):
        ip.interpolate(out, np.full((1, 3), np.nan))


def test_ordered_serial_loop_matches_interpolate(rng):
    n = 8
    pos = rng.uniform(0.0, BOX, (30, 3))
    u = rng.standard_normal((6, n, n, n))
    out = np.zeros((30, 6))
    order = rng.permutation(30)
    ip.interpolate_ordered(u, pos, order, BOX / n, 0, 3, out)
    assert np.array_equal(out, ip.interpolate(u, pos))


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_derivative_and_interpolant_gradient(kernel, rng):
    dphi = ip.dphi_roma3 if kernel == "roma3" else ip.dphi_peskin4
    eps = 1e-6
    for r in (-1.7, -1.2, -0.8, -0.3, 0.1, 0.45, 0.6, 1.1, 1.4, 1.9):
        fd = (ip.kernel_weights(r + eps, kernel) - ip.kernel_weights(r - eps, kernel)) / (2 * eps)
        assert abs(dphi(r) - float(fd)) < 1e-8
    # Σ_j φ'(r − j) = 0 (the derivative of the partition of unity)
    r = np.linspace(-0.5, 0.5, 11)
    assert max(abs(sum(dphi(x - j) for j in range(-3, 4))) for x in r) < 1e-13
    n = 10
    u = rng.standard_normal((3, n, n, n))
    pos = rng.uniform(0.0, BOX, (12, 3))
    g = ip.interpolate_gradient(u, pos, kernel=kernel)
    h = 1e-6
    for a in range(3):
        dp = np.zeros(3)
        dp[a] = h
        fd = ip.interpolate(u, pos + dp, kernel=kernel) - ip.interpolate(u, pos - dp, kernel=kernel)
        assert np.max(np.abs(g[:, :, a] - fd / (2 * h))) < 1e-6


@pytest.mark.parametrize("kernel", KERNELS)
def test_spread_gives_the_same_bits_for_any_number_of_slab_blocks(kernel, rng):
    # the blocks of x-slabs are the threads' shares; each node's sum runs in cell order anyway
    n = 16
    h = BOX / n
    pos = rng.uniform(-0.5, BOX + 0.5, (400, 3))
    pos[:8, 0] = np.arange(8) * 2 * h  # on block edges and nodes
    F = rng.standard_normal((400, 3))
    code, support = ip.KERNELS[kernel]
    order = ip.cell_order(pos, h, n)
    one = np.zeros((3, n, n, n))
    ip._spread(F, pos, order, h, code, support, one, 1, False)
    assert np.max(np.abs(one - ip.spread_reference(F, pos, n, kernel=kernel))) < 1e-12
    for blocks in (2, 3, 5, 16):
        out = np.zeros((3, n, n, n))
        ip._spread(F, pos, order, h, code, support, out, blocks, False)
        assert np.array_equal(out, one), blocks
        dirty = np.full((3, n, n, n), np.nan)  # zeroed by the blocks themselves
        ip._spread(F, pos, order, h, code, support, dirty, blocks, True)
        assert np.array_equal(dirty, one), blocks
    again = one.copy()  # without clearing, the sums are added to what is there
    assert np.allclose(ip.spread(F, pos, n, kernel=kernel, out=again), 2.0 * one, rtol=1e-12)
    assert np.array_equal(ip.spread(F, pos, n, kernel=kernel, out=again, clear_out=True), one)
    with pytest.raises(ValueError, match=r"forces must have shape \(n, 3\)"):
        ip.spread(F[:, :2], pos, n)


def test_cell_order_is_the_stable_argsort_of_the_cell_key(rng):
    n = 16
    h = BOX / n
    pos = rng.uniform(-0.5, BOX + 0.5, (3000, 3))
    pos[:50] = pos[50:100]  # ties: same cell, index order kept
    pos[100:110] = np.arange(10)[:, None] * h  # on nodes
    order = ip.cell_order(pos, h, n)
    assert order.dtype == np.int64
    assert np.array_equal(order, ip.cell_order_reference(pos, h, n))
    assert ip.cell_order(pos[:0], h, n).shape == (0,)
