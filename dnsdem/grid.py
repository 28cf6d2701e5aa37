"""Spectral grid of the (2π)³ box: wavenumbers, dealiasing masks, Parseval weights.

Built from a :class:`dnsdem.fft.SpectralPlan`, so it holds only the local block's 1-D
wavenumber arrays (no global-array assumption). ``docs/dem-models.md``, fluid phase.

Dealiasing rules
----------------
``"2/3"`` (default)
    Orszag's cubic truncation: keep modes with |k_x|, |k_y|, |k_z| < N/3 (this also drops the
    Nyquist modes). Quadratic products are then alias-free.
``"spherical"``
    Spherical truncation |k| < √2·N/3 (and |k_i| < N/2). Without phase shifting this leaves
    some aliasing; it is provided as the alternative truncation (k_max·η larger by √2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dnsdem.fft import SpectralPlan
from smolagg._checks import choice

DEALIAS_RULES = ("2/3", "spherical")


@dataclass(frozen=True, eq=False)
class SpectralGrid:
    """Local wavenumbers and masks of a plan (see module docstring)."""

    plan: SpectralPlan
    dealias: str
    kx: np.ndarray
    ky: np.ndarray
    kz: np.ndarray
    keep_x: np.ndarray
    keep_y: np.ndarray
    keep_z: np.ndarray
    k2max: float
    wz: np.ndarray

    @classmethod
    def from_plan(cls, plan: SpectralPlan, dealias: str = "2/3") -> SpectralGrid:
        """Build the grid of ``plan`` with the dealiasing rule ``dealias``."""
        choice("dealias", dealias, DEALIAS_RULES)
        kx, ky, kz = plan.local_wavenumbers()
        N = plan.N
        if dealias == "2/3":
            lim, k2max = N / 3.0, math.inf
        else:
            lim, k2max = N / 2.0, 2.0 * N * N / 9.0
        return cls(
            plan=plan,
            dealias=dealias,
            kx=kx,
            ky=ky,
            kz=kz,
            keep_x=np.abs(kx) < lim,
            keep_y=np.abs(ky) < lim,
            keep_z=np.abs(kz) < lim,
            k2max=k2max,
            wz=plan.rfft_weights(),
        )

    @property
    def N(self) -> int:
        """Nodes per direction."""
        return self.plan.N

    @property
    def dx(self) -> float:
        """Grid spacing Δx = 2π/N."""
        return 2.0 * math.pi / self.N

    @property
    def kmax(self) -> float:
        """Largest retained wavenumber magnitude used for k_max·η: N/3 or √2·N/3."""
        return self.N / 3.0 if self.dealias == "2/3" else math.sqrt(2.0) * self.N / 3.0

    @property
    def band(self) -> int:
        """Largest |k_i| along any axis that the dealiasing keeps (2/3 rule at N = 128: 42).

        Every retained mode lies in the box |k_x|, |k_y|, k_z ≤ band, which is what the plan's
        band-limited transforms need (:meth:`dnsdem.fft.SpectralPlan.backward_band`)."""
        N = self.N
        lim = N / 3.0 if self.dealias == "2/3" else N / 2.0
        band = math.ceil(lim) - 1
        if math.isfinite(self.k2max):
            band = min(band, math.ceil(math.sqrt(self.k2max)) - 1)
        return band

    def k2(self) -> np.ndarray:
        """|k|² on the local spectral block (allocates; diagnostics and references only)."""
        return (
            self.kx[:, None, None] ** 2 + self.ky[None, :, None] ** 2 + self.kz[None, None, :] ** 2
        )

    def mask(self) -> np.ndarray:
        """Boolean dealiasing mask on the local block, k = 0 excluded (allocates)."""
        m = self.keep_x[:, None, None] & self.keep_y[None, :, None] & self.keep_z[None, None, :]
        m = m & (self.k2() < self.k2max)
        m[self.k2() == 0] = False
        return m

    def weights(self) -> np.ndarray:
        """Parseval weight of every local mode, broadcast to the block (allocates)."""
        return np.broadcast_to(self.wz[None, None, :], self.plan.spectral_shape)

    def integrating_factors(self, nu: float, dt: float) -> tuple[np.ndarray, ...]:
        """Per-axis factors of E = exp(−ν|k|²Δt) = e_x[k_x] e_y[k_y] e_z[k_z]."""
        return (
            np.exp(-nu * dt * self.kx**2),
            np.exp(-nu * dt * self.ky**2),
            np.exp(-nu * dt * self.kz**2),
        )
