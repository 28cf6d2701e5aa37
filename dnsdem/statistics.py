"""Turbulence diagnostics of seed Eq. (2) and Table I, and their time averages.

``docs/dem-models.md``, fluid phase: the shell spectrum E(k) = Σ_{k−½ ≤ |k'| < k+½} |û_{k'}|²/2
(Parseval weights of the real FFT), q = Σ E(k), ε = 2ν Σ k² E(k) (evaluated mode by mode with the
exact |k|², which is seed Eq. (2) without the shell-binning error), and

    u′ = (2q/3)^{1/2},  λ = (15νu′²/ε)^{1/2},  Re_λ = u′λ/ν = q(20/(3νε))^{1/2},
    η = (ν³/ε)^{1/4},   τ_k = (ν/ε)^{1/2},      T_e = u′²/ε,

plus k_max·η, the velocity-derivative skewness S = ⟨(∂_i u_i)³⟩/⟨(∂_i u_i)²⟩^{3/2} (mean over
i, no summation), the vorticity check ε_ω = ν⟨|ω|²⟩ and the CFL number max(|u|+|v|+|w|)Δt/Δx.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from dnsdem.grid import SpectralGrid
from smolagg._checks import positive

#: Table I of the seed paper (nondimensional).
TABLE_I = {
    "u_rms": 0.28,
    "eps": 0.0105,
    "nu": 0.001,
    "Re_lambda": 93.0,
    "eta": 0.0175,
    "tau_k": 0.31,
    "T_e": 7.4,
}


def mode_energy(grid: SpectralGrid, uh: np.ndarray) -> np.ndarray:
    """|û_k|²/2 of every local mode with its Parseval weight (sums to q)."""
    power = np.einsum("i...,i...->...", uh.real, uh.real)
    power += np.einsum("i...,i...->...", uh.imag, uh.imag)
    return 0.5 * grid.weights() * power


def energy_spectrum(
    grid: SpectralGrid, uh: np.ndarray, e_mode: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Shell spectrum (k, E(k)) for k = 0, 1, …, with shells of unit width centred on k
    (``e_mode``: :func:`mode_energy` of uh if already at hand)."""
    shell = np.rint(np.sqrt(grid.k2())).astype(np.int64)
    if e_mode is None:
        e_mode = mode_energy(grid, uh)
    nshell = int(grid.plan.allreduce_max(int(shell.max()))) + 1
    E = grid.plan.allreduce_sum(np.bincount(shell.ravel(), e_mode.ravel(), minlength=nshell))
    return np.arange(nshell, dtype=float), E


def taylor_microscale(u_rms: float, eps: float, nu: float) -> float:
    """λ = (15 ν u′²/ε)^{1/2} [L0]."""
    return math.sqrt(15.0 * nu * u_rms**2 / eps)


def kolmogorov_length(eps: float, nu: float) -> float:
    """η = (ν³/ε)^{1/4} [L0]."""
    return (nu**3 / eps) ** 0.25


def kolmogorov_time(eps: float, nu: float) -> float:
    """τ_k = (ν/ε)^{1/2} [T0]."""
    return math.sqrt(nu / eps)


@dataclass(frozen=True)
class FlowStatistics:
    """One snapshot of the Table I quantities (nondimensional; see module docstring)."""

    time: float
    q: float
    eps: float
    eps_vorticity: float
    u_rms: float
    lambda_: float
    Re_lambda: float
    eta: float
    tau_k: float
    T_e: float
    kmax_eta: float
    skewness: float
    cfl: float

    @classmethod
    def from_budget(
        cls,
        q: float,
        eps: float,
        nu: float,
        kmax: float,
        time: float = 0.0,
        eps_vorticity: float = math.nan,
        skewness: float = math.nan,
        cfl: float = math.nan,
    ) -> FlowStatistics:
        """Derived scales from q and ε (seed Eq. 2, Table I)."""
        positive("q", q)
        positive("eps", eps)
        u = math.sqrt(2.0 * q / 3.0)
        lam = taylor_microscale(u, eps, nu)
        eta = kolmogorov_length(eps, nu)
        return cls(
            time=time,
            q=q,
            eps=eps,
            eps_vorticity=eps_vorticity,
            u_rms=u,
            lambda_=lam,
            Re_lambda=u * lam / nu,
            eta=eta,
            tau_k=kolmogorov_time(eps, nu),
            T_e=u * u / eps,
            kmax_eta=kmax * eta,
            skewness=skewness,
            cfl=cfl,
        )

    def as_dict(self) -> dict:
        """Plain dict of the fields."""
        return asdict(self)


STAT_FIELDS = tuple(f.name for f in fields(FlowStatistics))


def flow_statistics(solver) -> FlowStatistics:
    """All diagnostics of a :class:`dnsdem.timestepping.FluidSolver`'s current field.

    Costs 9 inverse FFTs (u, ω, ∂_i u_i); it does not disturb the solver state.
    """
    plan, grid, nu, dt = solver.plan, solver.grid, solver.config.nu, solver.config.dt
    uh = solver.uh
    e_mode = mode_energy(grid, uh)
    _, E = energy_spectrum(grid, uh, e_mode)
    q = float(E.sum())
    # ε = 2ν Σ_k |k|² |û_k|²/2 with the exact |k|² of every mode (the shell sum 2ν Σ k² E(k)
    # with shell-centre k differs by O(1/k²) per shell); equals ν⟨|ω|²⟩ to round-off.
    eps = float(2.0 * nu * plan.allreduce_sum(float(np.vdot(grid.k2(), e_mode))))
    kx = grid.kx[:, None, None]
    ky = grid.ky[None, :, None]
    kz = grid.kz[None, None, :]
    n3 = float(plan.N) ** 3
    u = plan.backward(uh)
    umax = plan.allreduce_max(float(np.max(np.abs(u).sum(axis=0))))
    wh = plan.empty_spectral(3)
    wh[0] = 1j * (ky * uh[2] - kz * uh[1])
    wh[1] = 1j * (kz * uh[0] - kx * uh[2])
    wh[2] = 1j * (kx * uh[1] - ky * uh[0])
    w = plan.backward(wh, u)
    # vdot and einsum, not np.sum(w * w) or d**3: fewer temporaries, and d**3 is a slow pow()
    # (at 128³ these sums took 0.46 s of the 0.67 s per call; now the call takes 0.25 s)
    eps_w = nu * plan.allreduce_sum(float(np.vdot(w, w))) / n3
    wh[0] = 1j * kx * uh[0]
    wh[1] = 1j * ky * uh[1]
    wh[2] = 1j * kz * uh[2]
    d = plan.backward(wh, u)
    sq = d * d
    m2 = plan.allreduce_sum(np.einsum("ixyz->i", sq)) / n3
    m3 = plan.allreduce_sum(np.einsum("ixyz,ixyz->i", sq, d)) / n3
    skew = float(np.mean(m3 / m2**1.5))
    return FlowStatistics.from_budget(
        q,
        eps,
        nu,
        grid.kmax,
        time=solver.time,
        eps_vorticity=float(eps_w),
        skewness=skew,
        cfl=umax * dt / grid.dx,
    )


@dataclass(frozen=True)
class TimeAverage:
    """Mean and standard deviation (the fluctuation) of each statistic over samples."""

    n_samples: int
    t_start: float
    t_end: float
    mean: dict
    std: dict

    @classmethod
    def from_samples(cls, samples: np.ndarray) -> TimeAverage:
        """From an array (n_samples, len(STAT_FIELDS)) of :class:`FlowStatistics` rows."""
        samples = np.asarray(samples, dtype=float)
        if samples.ndim != 2 or samples.shape[0] == 0:
            raise ValueError("samples must be a non-empty (n, fields) array")
        mean = dict(zip(STAT_FIELDS, samples.mean(axis=0).tolist(), strict=True))
        std = dict(zip(STAT_FIELDS, samples.std(axis=0).tolist(), strict=True))
        return cls(samples.shape[0], float(samples[0, 0]), float(samples[-1, 0]), mean, std)

    def deviation_from_table_i(self) -> dict:
        """Relative deviation (mean − paper)/paper of u′, ε, Re_λ, η, τ_k, T_e."""
        keys = ("u_rms", "eps", "Re_lambda", "eta", "tau_k", "T_e")
        return {k: self.mean[k] / TABLE_I[k] - 1.0 for k in keys}


def as_row(stats: FlowStatistics) -> np.ndarray:
    """The statistics as one float row in :data:`STAT_FIELDS` order."""
    return np.array([getattr(stats, f) for f in STAT_FIELDS], dtype=float)
