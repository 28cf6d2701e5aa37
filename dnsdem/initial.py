"""Initial velocity fields: seeded random solenoidal turbulence and the Taylor–Green vortex.

``docs/dem-models.md``, fluid phase. The random field is a Gaussian field drawn in physical
space (so Hermitian symmetry is automatic), transformed, projected with P(k), dealiased, and
rescaled shell by shell to E0(k) = C k⁴ exp(−2(k/k_p)²) with C set so that Σ_k E0(k) = q0.
"""

from __future__ import annotations

import numpy as np

from dnsdem.fft import SpectralPlan
from dnsdem.grid import SpectralGrid
from smolagg._checks import positive


def model_spectrum(k: np.ndarray, k_peak: float) -> np.ndarray:
    """Unnormalised model spectrum k⁴ exp(−2(k/k_p)²) [arbitrary units]."""
    k = np.asarray(k, dtype=float)
    return k**4 * np.exp(-2.0 * (k / k_peak) ** 2)


def project(grid: SpectralGrid, uh: np.ndarray) -> np.ndarray:
    """In place: û ← P(k)·û, dealiased, k = 0 removed. Returns ``uh``."""
    kx = grid.kx[:, None, None]
    ky = grid.ky[None, :, None]
    kz = grid.kz[None, None, :]
    k2 = grid.k2()
    safe = np.where(k2 == 0.0, 1.0, k2)
    div = (kx * uh[0] + ky * uh[1] + kz * uh[2]) / safe
    uh[0] -= kx * div
    uh[1] -= ky * div
    uh[2] -= kz * div
    uh[:, ~grid.mask()] = 0.0
    return uh


def random_solenoidal(
    plan: SpectralPlan, grid: SpectralGrid, q0: float, k_peak: float = 2.5, seed: int = 0
) -> np.ndarray:
    """Seeded random solenoidal spectrum û with Σ E(k) = q0 and shape E0(k) [nondim].

    Parameters
    ----------
    plan, grid
        Plan and grid of the box.
    q0 : float
        Kinetic energy ½⟨|u|²⟩ of the field.
    k_peak : float
        Peak wavenumber k_p of E0.
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives the same field.
    """
    positive("q0", q0)
    positive("k_peak", k_peak)
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((3, *plan.real_shape))
    uh = project(grid, plan.forward(u))
    kmag = np.sqrt(grid.k2())
    shell = np.rint(kmag).astype(np.int64)
    w = grid.weights()
    nshell = int(plan.allreduce_max(int(shell.max()))) + 1
    e_mode = 0.5 * w * np.sum(np.abs(uh) ** 2, axis=0)
    e_now = plan.allreduce_sum(np.bincount(shell.ravel(), e_mode.ravel(), minlength=nshell))
    target = model_spectrum(np.arange(nshell), k_peak)
    target[e_now == 0.0] = 0.0
    target *= q0 / target.sum()
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(e_now > 0.0, np.sqrt(target / e_now), 0.0)
    uh *= factor[shell][None]
    return uh


def taylor_green(plan: SpectralPlan) -> np.ndarray:
    """Spectrum of u = (sin x cos y cos z, −cos x sin y cos z, 0); q = 1/8."""
    x, y, z = plan.local_coordinates()
    X = x[:, None, None]
    Y = y[None, :, None]
    Z = z[None, None, :]
    u = plan.empty_real(3)
    u[0] = np.sin(X) * np.cos(Y) * np.cos(Z)
    u[1] = -np.cos(X) * np.sin(Y) * np.cos(Z)
    u[2] = 0.0
    return plan.forward(u).copy()
