"""Each numba kernel against its plain numpy twin in dnsdem.reference (16³; also no-JIT)."""

import numpy as np
import pytest

from dnsdem import kernels, reference

pytestmark = pytest.mark.numba

TOL = 1e-14  # relative, round-off of a handful of flops per entry


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


def test_velocity_vorticity(grid16, random_uh16):
    g = grid16
    out6 = np.empty((6, *random_uh16.shape[1:]), dtype=complex)
    kernels.velocity_vorticity_spectra(random_uh16, g.kx, g.ky, g.kz, out6)
    assert np.array_equal(out6[:3], random_uh16)
    assert _rel(out6[3:], reference.curl(random_uh16)) < TOL


def test_cross_product(rng):
    f6 = rng.standard_normal((6, 16, 16, 16))
    out = np.empty((3, 16, 16, 16))
    part = np.zeros((16, 2))
    kernels.cross_product(f6, out, part)
    assert _rel(out, np.cross(f6[:3], f6[3:], axis=0)) < TOL
    assert part[:, 1].max() == pytest.approx(np.abs(f6[:3]).sum(axis=0).max(), rel=1e-15)
    assert np.all(part[:, 0] == 0.0)
    fp = rng.standard_normal((3, 16, 16, 16))
    kernels.cross_product_force(f6, fp, out, part)
    assert _rel(out, np.cross(f6[:3], f6[3:], axis=0) + fp) < TOL
    assert part[:, 0].sum() == pytest.approx(np.sum(f6[:3] * fp), rel=1e-12)


@pytest.mark.parametrize("first", [True, False])
def test_ab2_update(grid16, plan16, random_uh16, rng, first):
    g, plan = grid16, plan16
    N, nu, dt, A, kf2 = 16, 0.01, 0.01, 0.3, 25.0
    uh = random_uh16
    nprev = reference.project(plan.forward(rng.standard_normal((3, N, N, N))))
    nprev[:, ~reference.dealias_mask(N)] = 0.0
    new_ref, nh_ref, _ = reference.ab2_step(uh, nprev, nu, dt, A, kf2, first)
    # raw nonlinear input as the kernel receives it (unnormalised forward DFT of u × ω)
    u = np.fft.irfftn(uh, s=(N, N, N), axes=(1, 2, 3)) * N**3
    w = np.fft.irfftn(reference.curl(uh), s=(N, N, N), axes=(1, 2, 3)) * N**3
    nl = np.fft.rfftn(np.cross(u, w, axis=0), axes=(1, 2, 3))
    u_k, np_k = uh.copy(), nprev.copy()
    out6 = np.empty((6, *uh.shape[1:]), dtype=complex)
    part = np.zeros((N, 3))
    ex, ey, ez = g.integrating_factors(nu, dt)
    kernels.ab2_update(
        u_k, nl, np_k, g.kx, g.ky, g.kz, g.keep_x, g.keep_y, g.keep_z, g.k2max,
        ex, ey, ez, g.wz, plan.forward_scale, A, kf2, dt, first, out6, part,
    )  # fmt: skip
    assert _rel(u_k, new_ref) < 1e-13
    assert _rel(np_k, nh_ref) < 1e-13
    assert np.array_equal(out6[:3], u_k)
    assert _rel(out6[3:], reference.curl(u_k)) < 1e-13
    q, qf, ens = reference.energies(u_k, kf2)
    assert np.allclose(kernels.reduce_partial(part), [q, qf, ens], rtol=1e-13, atol=0)


def test_projected_rhs_and_energies(grid16, random_uh16):
    g, N = grid16, 16
    uh = random_uh16
    u = np.fft.irfftn(uh, s=(N, N, N), axes=(1, 2, 3)) * N**3
    w = np.fft.irfftn(reference.curl(uh), s=(N, N, N), axes=(1, 2, 3)) * N**3
    nl = np.fft.rfftn(np.cross(u, w, axis=0), axes=(1, 2, 3))
    out = np.empty_like(uh)
    kernels.projected_rhs(
        uh, nl, g.kx, g.ky, g.kz, g.keep_x, g.keep_y, g.keep_z, g.k2max,
        1.0 / N**3, 0.2, 25.0, 0.01, out,
    )  # fmt: skip
    assert _rel(out, reference.rhs(uh, 0.01, 0.2, 25.0)) < 1e-13
    part = np.zeros((N, 3))
    kernels.spectral_energies(uh, g.kx, g.ky, g.kz, g.wz, 25.0, part)
    assert np.allclose(
        kernels.reduce_partial(part), reference.energies(uh, 25.0), rtol=1e-13, atol=0
    )
