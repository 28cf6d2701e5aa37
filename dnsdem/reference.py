"""Plain numpy twins of the fused kernels: the naive, allocate-everything pseudospectral step.

Used by the tests (each numba kernel against its twin) and by the benchmark as the
``numpy.fft`` baseline. Same equations as :mod:`dnsdem.timestepping` (``docs/dem-models.md``,
fluid phase), written as directly as possible; wavenumber grids are built here from N alone.
"""

from __future__ import annotations

import numpy as np


def wavevectors(N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Broadcastable integer wavenumbers (k_x, k_y, k_z) of the rfft layout."""
    k = np.fft.fftfreq(N, 1.0 / N)
    kz = np.arange(N // 2 + 1, dtype=float)
    return k[:, None, None], k[None, :, None], kz[None, None, :]


def dealias_mask(N: int, rule: str = "2/3") -> np.ndarray:
    """Retained modes: |k_i| < N/3 (cubic) or |k| < √2N/3 with |k_i| < N/2; k = 0 dropped."""
    kx, ky, kz = wavevectors(N)
    lim = N / 3.0 if rule == "2/3" else N / 2.0
    m = (np.abs(kx) < lim) & (np.abs(ky) < lim) & (np.abs(kz) < lim)
    k2 = kx**2 + ky**2 + kz**2
    if rule != "2/3":
        m = m & (k2 < 2.0 * N * N / 9.0)
    return m & (k2 > 0)


def parseval_weights(N: int) -> np.ndarray:
    """Weight 2 on 0 < k_z < N/2, else 1, broadcast to (N, N, N//2+1)."""
    w = np.full(N // 2 + 1, 2.0)
    w[0] = 1.0
    if N % 2 == 0:
        w[-1] = 1.0
    return np.broadcast_to(w[None, None, :], (N, N, N // 2 + 1))


def curl(uh: np.ndarray) -> np.ndarray:
    """ω̂ = i k × û."""
    N = uh.shape[1]
    kx, ky, kz = wavevectors(N)
    return 1j * np.stack(
        [ky * uh[2] - kz * uh[1], kz * uh[0] - kx * uh[2], kx * uh[1] - ky * uh[0]]
    )


def project(vh: np.ndarray) -> np.ndarray:
    """P(k)·v̂ = v̂ − k(k·v̂)/|k|² (k = 0 left unchanged)."""
    N = vh.shape[1]
    kx, ky, kz = wavevectors(N)
    k2 = kx**2 + ky**2 + kz**2
    k2[0, 0, 0] = 1.0
    div = (kx * vh[0] + ky * vh[1] + kz * vh[2]) / k2
    return np.stack([vh[0] - kx * div, vh[1] - ky * div, vh[2] - kz * div])


def energies(uh: np.ndarray, kf2: float) -> tuple[float, float, float]:
    """(q, q_f, Σ k²|û|²/2)."""
    N = uh.shape[1]
    kx, ky, kz = wavevectors(N)
    k2 = kx**2 + ky**2 + kz**2
    e = 0.5 * parseval_weights(N) * np.sum(np.abs(uh) ** 2, axis=0)
    band = (k2 < kf2) & (k2 > 0)
    return float(e.sum()), float(e[band].sum()), float((k2 * e).sum())


def nonlinear(uh: np.ndarray, f_P: np.ndarray | None = None, rule: str = "2/3"):
    """P·mask·FFT{u × ω + f_P}/N³ with numpy.fft; returns (N̂, Π_p = ⟨u·f_P⟩)."""
    N = uh.shape[1]
    s = (N, N, N)
    u = np.fft.irfftn(uh, s=s, axes=(1, 2, 3)) * N**3
    w = np.fft.irfftn(curl(uh), s=s, axes=(1, 2, 3)) * N**3
    c = np.cross(u, w, axis=0)
    power = 0.0
    if f_P is not None:
        c = c + f_P
        power = float(np.mean(np.sum(u * f_P, axis=0)))
    nh = project(np.fft.rfftn(c, axes=(1, 2, 3)) / N**3)
    nh[:, ~dealias_mask(N, rule)] = 0.0
    return nh, power


def ab2_step(
    uh: np.ndarray,
    nprev: np.ndarray,
    nu: float,
    dt: float,
    A: float,
    kf2: float,
    first: bool,
    f_P: np.ndarray | None = None,
    rule: str = "2/3",
):
    """One IF-AB2 step; returns (û^{n+1}, N̂^n, Π_p). See :mod:`dnsdem.timestepping`."""
    N = uh.shape[1]
    kx, ky, kz = wavevectors(N)
    k2 = kx**2 + ky**2 + kz**2
    nh, power = nonlinear(uh, f_P, rule)
    band = (k2 < kf2) & (k2 > 0)
    nh = nh + A * uh * band
    E = np.exp(-nu * k2 * dt)
    if first:
        new = E * (uh + dt * nh)
    else:
        new = E * uh + 0.5 * dt * (3.0 * E * nh - E**2 * nprev)
    mask = dealias_mask(N, rule)
    new[:, ~mask] = 0.0
    nh[:, ~mask] = 0.0
    return new, nh, power


def rhs(uh, nu: float, A: float, kf2: float, f_P=None, rule: str = "2/3"):
    """dû/dt = N̂ + A û[band] − ν k² û (masked)."""
    N = uh.shape[1]
    kx, ky, kz = wavevectors(N)
    k2 = kx**2 + ky**2 + kz**2
    nh, _ = nonlinear(uh, f_P, rule)
    band = (k2 < kf2) & (k2 > 0)
    out = nh + (A * band - nu * k2) * uh
    out[:, ~dealias_mask(N, rule)] = 0.0
    return out
