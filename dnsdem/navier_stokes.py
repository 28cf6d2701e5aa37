"""Incompressible Navier–Stokes in rotational form on the (2π)³ box, seed Eq. (1b).

    ∂u/∂t = u × ω − ∇Π + ν∇²u + f_F + f_P,   ∇·u = 0,   Π = p/ρ_f + |u|²/2.

In Fourier space, with the projector P(k) = I − k kᵀ/|k|² (which removes ∇Π),

    dû/dt = −ν|k|² û + P(k)·[F{u × ω} + f̂_F + f̂_P]      (docs/dem-models.md)

:class:`FluidConfig` holds the case parameters; :class:`NavierStokes` evaluates the pieces of
the right-hand side with the fused kernels of :mod:`dnsdem.kernels` on the plan's own
buffers: 6 inverse FFTs (u, ω) and 3 forward FFTs (u × ω + f_P) per evaluation, band-limited
(pruned) to the dealiased modes where the plan can.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from dnsdem import kernels
from dnsdem.fft import SpectralPlan
from dnsdem.forcing import LundgrenForcing
from dnsdem.grid import DEALIAS_RULES, SpectralGrid
from smolagg._checks import choice, positive

SCHEMES = ("ab2", "rk4")


@dataclass(frozen=True)
class FluidConfig:
    """Parameters of one forced-turbulence case, in the seed paper's units (Table I).

    Parameters
    ----------
    N : int
        Nodes per direction of the (2π)³ box. Paper: 128.
    nu : float
        Kinematic viscosity ν [L0²/T0]. Paper: 0.001.
    dt : float
        Fluid time step Δt_F [T0]. Paper: 0.005.
    scheme : {"ab2", "rk4"}
        Integrating-factor AB2 (the paper's scheme) or classical RK4 (reference).
    dealias : {"2/3", "spherical"}
        Truncation rule, see :mod:`dnsdem.grid`.
    forcing : LundgrenForcing or None
        Band forcing; ``None`` for decaying (unforced) runs.
    seed : int
        Seed of the random initial field.
    k_peak : float
        Peak wavenumber k_p of the initial spectrum E0 ∝ k⁴ exp(−2(k/k_p)²).
    q_init : float or None
        Initial kinetic energy (default: the forcing target, or 0.113).
    """

    N: int = 128
    nu: float = field(default=0.001, metadata={"unit": "L0^2/T0"})
    dt: float = field(default=0.005, metadata={"unit": "T0"})
    scheme: str = "ab2"
    dealias: str = "2/3"
    forcing: LundgrenForcing | None = field(default_factory=LundgrenForcing)
    seed: int = 0
    k_peak: float = 2.5
    q_init: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.N, bool) or not isinstance(self.N, (int, np.integer)) or self.N < 4:
            raise ValueError(f"N must be an integer >= 4, got {self.N!r}")
        if self.N % 2:
            raise ValueError(
                f"N must be even (the real-FFT layout, the Nyquist modes and the dealiasing "
                f"masks assume it), got {self.N}"
            )
        positive("nu", self.nu, "L0^2/T0")
        positive("dt", self.dt, "T0")
        choice("scheme", self.scheme, SCHEMES)
        choice("dealias", self.dealias, DEALIAS_RULES)
        positive("k_peak", self.k_peak)
        if self.q_init is not None:
            positive("q_init", self.q_init)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"seed must be an integer, got {self.seed!r}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed!r}")

    @property
    def initial_energy(self) -> float:
        """Kinetic energy of the random initial field."""
        if self.q_init is not None:
            return self.q_init
        return self.forcing.q0 if self.forcing is not None else 0.113

    def as_dict(self) -> dict:
        """Plain dict (JSON-able) of the parameters; the forcing as a nested dict or None."""
        d = asdict(self)
        if self.forcing is not None:
            d["forcing"]["tau_r"] = "inf" if math.isinf(self.forcing.tau_r) else self.forcing.tau_r
        return d

    @classmethod
    def from_dict(cls, d: dict) -> FluidConfig:
        """Inverse of :meth:`as_dict`."""
        d = dict(d)
        f = d.get("forcing")
        if f is not None:
            f = dict(f)
            f["tau_r"] = math.inf if f["tau_r"] == "inf" else float(f["tau_r"])
            d["forcing"] = LundgrenForcing(**f)
        return cls(**d)


class NavierStokes:
    """Right-hand-side pieces of seed Eq. (1b) on a plan and grid.

    Parameters
    ----------
    plan : SpectralPlan
        FFT plan; its 3- and 6-component buffers are the work arrays.
    grid : SpectralGrid
        Wavenumbers and dealiasing masks of ``plan``.
    nu : float
        Kinematic viscosity [L0²/T0].
    """

    def __init__(self, plan: SpectralPlan, grid: SpectralGrid, nu: float) -> None:
        self.plan = plan
        self.grid = grid
        self.nu = positive("nu", nu)
        nx_real = plan.real_shape[0]
        nx_spec = plan.spectral_shape[0]
        self.real6 = plan.buffer_real(6)
        self.real3 = plan.buffer_real(3)
        self.spec6 = plan.buffer_spectral(6)
        self.spec3 = plan.buffer_spectral(3)
        self.phys_partial = np.zeros((nx_real, 2))
        self.spec_partial = np.zeros((nx_spec, 3))
        self.n_points = float(plan.N) ** 3

    def load_velocity_vorticity(self, uh: np.ndarray) -> None:
        """Fill the 6-component c2r input with (û, i k × û)."""
        g = self.grid
        kernels.velocity_vorticity_spectra(uh, g.kx, g.ky, g.kz, self.spec6)

    def nonlinear_raw(self, f_P: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
        """Unnormalised F{u × ω + f_P} from the loaded (û, ω̂), into the plan's 3-buffer.

        Both transforms are band-limited (:meth:`dnsdem.fft.SpectralPlan.backward_band`): the
        loaded spectra must vanish outside the dealiasing box, and the result is only valid
        inside it (all that the dealiased step reads). The 6-component spectral buffer is
        destroyed. Returns (buffer, Π_p = ⟨u·f_P⟩, max_x(|u|+|v|+|w|)).
        """
        self.plan.backward_band(self.spec6, self.real6, self.grid.band)
        return self.cross_and_forward(f_P)

    def cross_and_forward(self, f_P: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
        """As :meth:`nonlinear_raw`, from physical (u, ω) already in the 6-buffer."""
        p = self.plan
        if f_P is None:
            kernels.cross_product(self.real6, self.real3, self.phys_partial)
        else:
            if f_P.shape != self.real3.shape:
                raise ValueError(f"f_P must have shape {self.real3.shape}, got {f_P.shape}")
            kernels.cross_product_force(self.real6, f_P, self.real3, self.phys_partial)
        power = p.allreduce_sum(float(self.phys_partial[:, 0].sum())) / self.n_points
        umax = p.allreduce_max(float(self.phys_partial[:, 1].max()))
        p.forward_band(self.real3, self.spec3, self.grid.band)
        return self.spec3, power, umax

    def energies(self, uh: np.ndarray, kf2: float) -> tuple[float, float, float]:
        """(q, q_f, Σ k²|û|²/2) of ``uh``; ε = 2ν × the last entry."""
        g = self.grid
        kernels.spectral_energies(uh, g.kx, g.ky, g.kz, g.wz, kf2, self.spec_partial)
        tot = self.plan.allreduce_sum(kernels.reduce_partial(self.spec_partial))
        return float(tot[0]), float(tot[1]), float(tot[2])

    def rhs(
        self,
        uh: np.ndarray,
        out: np.ndarray,
        A,
        kf2: float,
        f_P: np.ndarray | None = None,
        nu: float | None = None,
    ) -> tuple[float, float, float]:
        """out = dû/dt (projected, dealiased, forced with coefficient A on |k|² < kf2).

        ``A`` is a number or a callable A(Π_p) (evaluated once Π_p is known).
        ``nu`` overrides the viscosity (0 gives the nonlinear term alone).
        Returns (A, Π_p, max(|u|+|v|+|w|)).
        """
        g = self.grid
        self.load_velocity_vorticity(uh)
        nl, power, umax = self.nonlinear_raw(f_P)
        if callable(A):
            A = float(A(power))
        kernels.projected_rhs(
            uh,
            nl,
            g.kx,
            g.ky,
            g.kz,
            g.keep_x,
            g.keep_y,
            g.keep_z,
            g.k2max,
            self.plan.forward_scale,
            A,
            kf2,
            self.nu if nu is None else nu,
            out,
        )
        return A, power, umax

    def nonlinear_term(self, uh: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """P(k)·F{u × ω}, dealiased (no viscosity, no forcing); allocates ``out`` if None."""
        if out is None:
            out = self.plan.empty_spectral(3)
        self.rhs(uh, out, 0.0, 0.0, nu=0.0)
        return out
