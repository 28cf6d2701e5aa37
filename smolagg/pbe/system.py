"""The contract between a population balance and the integrators, and its one scaling.

Every population system — the discrete Eq. (11) (:mod:`smolagg.pbe.discrete`), the sectional
schemes (:mod:`smolagg.pbe.sectional`), the low-rank FFT form (:mod:`smolagg.pbe.lowrank`) —
is integrated in scaled variables

    u = n/n_s,    s = t/t_s,    t_s = 1/(Γ_s n_s),

with n_s = Σ x_i n_i(0) the primaries' concentration [1/m³] (x_i the size of state i in
primaries) and Γ_s [m³/s] the number-weighted mean kernel of the start, so that SI inputs of
any magnitude and nondimensional ones (n0 = 1, K = 1) give the same numbers to the integrator.
The state vector is u for the resolved sizes followed by the system's extra states; the last
state always holds the primaries beyond the resolved range (lost, or in an overflow bin).

:class:`PopulationSystem` spells out what an integrator may ask of a system;
:class:`ScaledSystem` implements the scaling and the bookkeeping once for all of them.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from smolagg._checks import positive

__all__ = [
    "MAX_COLLISION_TIMES",
    "MIN_COLLISION_TIMES",
    "STIFF_RATE_SPREAD",
    "NewtonPreconditioner",
    "PopulationSystem",
    "ScaledSystem",
    "StretchedTime",
    "bdf_order_limit",
    "check_horizon",
    "check_output_times",
    "initial_distribution",
    "moments",
]

#: Γ(N, 1)/Γ(1, 1) above which CVODE's BDF is limited to order 3 by default. BDF4 and BDF5
#: are not A-stable, and the monomer-capture chain of a kernel whose rates spread this much
#: is stiff and strongly non-normal. Gelling gyration kernel at N = 10⁴ (spread 1e6), dense
#: path: 478 evaluations and 137 s at order 3 against 907 and 242 s at order 5, same result;
#: the low-rank solver's measurements are in :mod:`smolagg.pbe.lowrank`.
STIFF_RATE_SPREAD: float = 1e4


#: Longest horizon t_end/t_s that is integrated [collision times]. The mean size grows about
#: as t/t_s (constant kernel), so far past any resolved range; CVODE and scipy returned NaN
#: from 1e20–1e50 on.
MAX_COLLISION_TIMES: float = 1e15
#: Horizons shorter than this [collision times] are integrated in τ = t/t_end
#: (:class:`StretchedTime`): CVODE refused tstop = 1e-200 as "behind t = 0".
MIN_COLLISION_TIMES: float = 1e-6


def bdf_order_limit(gamma_n1: float, gamma_11: float) -> int:
    """Default highest BDF order for a kernel with Γ(N, 1) = ``gamma_n1`` and Γ(1, 1) =
    ``gamma_11`` [m³/s]: 3 if their ratio exceeds :data:`STIFF_RATE_SPREAD`, else 5."""
    spread = abs(gamma_n1 / gamma_11) if gamma_11 != 0 else math.inf
    return 3 if not spread <= STIFF_RATE_SPREAD else 5


# ---------------------------------------------------------------------------------------------
# input checks shared by every solver
def check_output_times(t_eval: object, name: str = "t_eval") -> np.ndarray:
    """Output times [s]: a 1-D array of >= 1 finite values >= 0, strictly increasing, with a
    last time > 0."""
    t = np.atleast_1d(np.asarray(t_eval, dtype=float))
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"{name} must be a 1-D array of output times")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{name} must be finite")
    if t[0] < 0:
        raise ValueError(f"{name} must be >= 0 (time since the start), got {t[0]:g}")
    if t[-1] <= 0:
        raise ValueError(f"{name}: the end time t_end must be > 0, got {t[-1]:g}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError(f"{name} must be strictly increasing (monotone output times)")
    return t


def initial_distribution(
    size_count: int, n0: float | None = None, n_init: object = None
) -> np.ndarray:
    """n(A, 0) [1/m³] for A = 1..N: monodisperse n(1) = n0, or the given ``n_init``.

    Exactly one of ``n0`` (> 0) and ``n_init`` (length N, finite, >= 0, not all zero) is used;
    ``n_init`` wins when both are given.
    """
    if n_init is not None:
        a = np.asarray(n_init, dtype=float)
        if a.shape != (size_count,):
            raise ValueError(f"n_init must have shape ({size_count},), got {a.shape}")
        if not np.all(np.isfinite(a)) or np.any(a < 0) or not np.any(a > 0):
            raise ValueError("n_init must be finite, >= 0 and not all zero [1/m^3]")
        return a.copy()
    if n0 is None:
        raise ValueError("give n0 (monodisperse start) or n_init")
    x = positive("n0", n0, "1/m^3")
    a = np.zeros(size_count)
    a[0] = x
    return a


def moments(n: np.ndarray, orders: tuple[int, ...] = (0, 1, 2), sizes: object = None):
    """Moments M_k = Σ_i x_i^k n_i [1/m³] of a distribution (..., N) at the sizes x_i
    [primaries] (default 1..N, the discrete sizes)."""
    n = np.asarray(n, dtype=float)
    x = np.arange(1, n.shape[-1] + 1, dtype=float) if sizes is None else np.asarray(sizes)
    return np.stack([n @ x**p for p in orders], axis=-1)


# ---------------------------------------------------------------------------------------------
class NewtonPreconditioner(Protocol):
    """An (approximate) inverse of the Newton matrix I − γJ that a system offers."""

    def setup(self, y: np.ndarray) -> None:
        """Linearise at the scaled state y."""

    def solve(self, y: np.ndarray, r: np.ndarray, gamma: float, out: np.ndarray) -> None:
        """out ≈ (I − γ J(y))⁻¹ r for the state y of the last :meth:`setup`."""


@runtime_checkable
class PopulationSystem(Protocol):
    """What the integrators of :mod:`smolagg.pbe.solvers` use of a population balance.

    Required: the layout (``sizes`` [primaries] of the resolved states, ``size_count``,
    ``n_states``), the scales (``n_scale`` [1/m³], ``time_scale`` [s]), ``initial_state``,
    ``rhs``, ``jvp`` (J·v), ``jacobian_diagonal``, ``absolute_tolerance`` (per state),
    ``beyond`` and ``mass_defect`` (bookkeeping), ``rate_spread`` (Γ(N, 1)/Γ(1, 1), for the
    BDF order limit) and ``loss_phrase`` (where the beyond-range primaries go, for warnings).

    Optional, announced by attributes: ``dense_jacobian`` (True: :meth:`jacobian` fills the
    dense J, from which CVODE takes dense LU or a triangular preconditioner) and
    :meth:`newton_preconditioner` (a :class:`NewtonPreconditioner` for matrix-free GMRES, or
    None).
    """

    sizes: np.ndarray
    n_scale: float
    dense_jacobian: bool

    @property
    def size_count(self) -> int: ...
    @property
    def n_states(self) -> int: ...
    @property
    def time_scale(self) -> float: ...
    @property
    def rate_spread(self) -> float: ...
    @property
    def loss_phrase(self) -> str: ...
    def initial_state(self) -> np.ndarray: ...
    def rhs(self, y: np.ndarray, out: np.ndarray) -> None: ...
    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None: ...
    def jvp(self, y: np.ndarray, v: np.ndarray, out: np.ndarray) -> None: ...
    def jacobian_diagonal(self, y: np.ndarray) -> np.ndarray: ...
    def newton_preconditioner(self) -> NewtonPreconditioner | None: ...
    def absolute_tolerance(self, atol: float) -> float | np.ndarray: ...
    def beyond(self, y: np.ndarray) -> np.ndarray: ...
    def mass_defect(self, y: np.ndarray) -> np.ndarray: ...


class ScaledSystem:
    """The scaling and bookkeeping shared by every population system.

    A subclass calls :meth:`_set_scaling` once with its sizes, start and mean kernel and
    provides ``rhs``, ``jvp`` and ``jacobian_diagonal`` (and ``jacobian`` if
    ``dense_jacobian``). ``extra_states`` counts the states after the resolved sizes; the last
    of them holds the primaries beyond the resolved range.
    """

    extra_states: int = 1
    dense_jacobian: bool = False
    sizes: np.ndarray
    n_init: np.ndarray
    n_scale: float
    rate_scale: float

    def _set_scaling(
        self, sizes: np.ndarray, n_init: np.ndarray, mean_rate: float, max_rate: float
    ) -> None:
        """Store n_s = Σ x_i n_i(0) and Γ_s = ``mean_rate`` (the kernel averaged over pairs of
        the start, [m³/s]; ``max_rate`` or 1 if that is not > 0). Works on frozen dataclasses."""
        rate = float(mean_rate)
        if not rate > 0:
            rate = float(max_rate) if max_rate > 0 else 1.0
        object.__setattr__(self, "sizes", np.asarray(sizes, dtype=float))
        object.__setattr__(self, "n_init", np.asarray(n_init, dtype=float))
        object.__setattr__(self, "n_scale", float(self.sizes @ self.n_init))
        object.__setattr__(self, "rate_scale", rate)

    @property
    def size_count(self) -> int:
        """Number of resolved sizes (N, or the number of sections)."""
        return int(self.sizes.size)

    @property
    def n_states(self) -> int:
        """Length of the state vector: the resolved sizes plus the extra states."""
        return self.size_count + self.extra_states

    @property
    def time_scale(self) -> float:
        """1/(Γ_s n_s) [s]: one unit of scaled time (inf if Γ_s n_s underflows to 0)."""
        rate = self.rate_scale * self.n_scale
        return 1.0 / rate if rate > 0 else math.inf

    @property
    def rate_spread(self) -> float:
        """Γ(x_last, x_first)/Γ(x_first, x_first) of a dense kernel matrix ``kernel`` on the
        resolved sizes (Γ(N, 1)/Γ(1, 1) for the discrete sizes); inf if Γ(x_first, x_first) = 0."""
        k = self.kernel  # type: ignore[attr-defined]
        return float(k[-1, 0] / k[0, 0]) if k[0, 0] != 0 else math.inf

    @property
    def loss_phrase(self) -> str:
        """Where the beyond-range primaries go (used in warnings)."""
        return f"lost past N = {self.size_count}"

    def initial_state(self) -> np.ndarray:
        """Scaled initial state y(0)."""
        y = np.zeros(self.n_states)
        y[: self.size_count] = self.n_init / self.n_scale
        return y

    def absolute_tolerance(self, atol: float) -> float | np.ndarray:
        """Absolute tolerance per state for a scaled ``atol`` (here the same for all)."""
        return atol

    def newton_preconditioner(self) -> NewtonPreconditioner | None:
        """No preconditioner of its own (the driver builds one from the Jacobian)."""
        return None

    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None:
        """Dense Jacobian (only systems with ``dense_jacobian`` provide it); a method that needs
        one is refused for the others with a ValueError naming the alternative."""
        raise ValueError(
            f"{type(self).__name__} has no dense Jacobian: use a method that needs none "
            "(the matrix-free CVODE method of solve_fast, or 'rk45'/'dop853')"
        )

    def beyond(self, y: np.ndarray) -> np.ndarray:
        """Primaries beyond the resolved range, scaled (the last state), (nt,)."""
        return np.atleast_2d(y)[:, self.n_states - 1]

    def mass_defect(self, y: np.ndarray) -> np.ndarray:
        """1 − (Σ x_i u_i + beyond): the integrator's violation of mass conservation [-]."""
        y = np.atleast_2d(y)
        return 1.0 - (y[:, : self.size_count] @ self.sizes + self.beyond(y))


# ---------------------------------------------------------------------------------------------
def check_horizon(system: PopulationSystem, t_end: float) -> float:
    """The horizon t_end/t_s [collision times] of a solve; ValueError past
    :data:`MAX_COLLISION_TIMES` (almost always a unit slip in the kernel, n0 or t_eval)."""
    with np.errstate(divide="ignore", over="ignore"):
        horizon = float(np.float64(t_end) / np.float64(system.time_scale))
    if not horizon <= MAX_COLLISION_TIMES:
        rate = getattr(system, "rate_scale", math.nan)
        raise ValueError(
            f"t_eval[-1] = {t_end:g} s is {horizon:.3g} collision times 1/(Γ_s n_s) (Γ_s = "
            f"{rate:.3g} m^3/s, the start's mean kernel; n_s = {system.n_scale:.3g} 1/m^3, the "
            f"start's primaries from n0, n_init or density): the horizon must be in (0, "
            f"{MAX_COLLISION_TIMES:g}] collision times; check the units of the kernel, n0 and "
            "t_eval"
        )
    return horizon


class StretchedTime:
    """A system integrated in τ = t/t_end instead of s = t/t_s, for horizons t_end/t_s below
    :data:`MIN_COLLISION_TIMES` (e.g. a kernel of 1e-300 m³/s over 1 s): dy/dτ = σ dy/ds with
    σ = t_end/t_s, so the integrator always sees the horizon 1. Everything else is the wrapped
    system's (same states, tolerances and bookkeeping)."""

    def __init__(self, system: PopulationSystem, t_end: float) -> None:
        self.inner = system
        self.stretch = float(np.float64(t_end) / np.float64(system.time_scale))  # may be 0
        self._t_end = float(t_end)

    def __getattr__(self, name: str) -> object:
        return getattr(self.inner, name)

    @property
    def time_scale(self) -> float:
        """t_end [s]: one unit of τ."""
        return self._t_end

    @property
    def collision_time(self) -> float:
        """The wrapped system's 1/(Γ_s n_s) [s]."""
        return self.inner.time_scale

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/dτ into ``out``."""
        self.inner.rhs(y, out)
        out *= self.stretch

    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None:
        """σ J into ``out``."""
        self.inner.jacobian(y, out)
        out *= self.stretch

    def jvp(self, y: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        """σ J v into ``out``."""
        self.inner.jvp(y, v, out)
        out *= self.stretch

    def jacobian_diagonal(self, y: np.ndarray) -> np.ndarray:
        """σ diag J."""
        return self.stretch * self.inner.jacobian_diagonal(y)

    def newton_preconditioner(self) -> NewtonPreconditioner | None:
        """The wrapped system's, with γ scaled by σ: I − γ σ J."""
        own = self.inner.newton_preconditioner()
        if own is None:
            return None
        stretch = self.stretch

        class _Scaled:
            def setup(self, y: np.ndarray) -> None:
                own.setup(y)

            def solve(self, y: np.ndarray, r: np.ndarray, gamma: float, out: np.ndarray) -> None:
                own.solve(y, r, gamma * stretch, out)

        return _Scaled()
