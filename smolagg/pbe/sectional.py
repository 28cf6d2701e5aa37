"""Sectional population balance: the fixed-pivot method of Kumar & Ramkrishna (1996).

Agglomerates are represented at pivots x_0 < x_1 < … < x_{M−1} (sizes in primaries, need not
be integers, typically geometric so that 10⁶–10⁹ primaries fit in 100–300 sections). A
collision of pivots j ≤ k forms v = x_j + x_k; when x_i ≤ v < x_{i+1} the new agglomerate is
shared between the two neighbouring pivots with the fractions

    η_i = (x_{i+1} − v)/(x_{i+1} − x_i),   η_{i+1} = 1 − η_i,

which conserve both number and mass (primaries). With N_i [1/m³] at pivot i,

    dN_i/dt = Σ_{j≤k} (1 − ½δ_jk) η_i(x_j + x_k) Γ(x_j, x_k) N_j N_k − N_i Σ_k Γ(x_i, x_k) N_k.

This is seed Eq. (11) on a coarse grid; with the pivots 1, 2, …, N it *is* Eq. (11) with the
``drop`` truncation. Products larger than the last pivot leave (mass flux integrated as an
extra state, as in :mod:`smolagg.pbe`). The right-hand side and the analytic Jacobian are
vectorised (``np.bincount`` over precomputed pair → pivot maps); integration reuses the
integrators of :mod:`smolagg.solvers`.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from smolagg._checks import choice, positive
from smolagg.pbe import LOSS_WARNING_LEVEL, AccuracyWarning, GelationWarning, check_output_times
from smolagg.solvers import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, METHODS

KernelFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]


# ---------------------------------------------------------------------------------------------
# grids
def geometric_grid(x_max: float, sections: int, x_min: float = 1.0) -> np.ndarray:
    """Pivots x_min · r^i, i = 0..sections−1, ending at x_max [primaries]."""
    lo = positive("x_min", x_min)
    hi = positive("x_max", x_max)
    if hi <= lo or int(sections) < 2:
        raise ValueError("need x_max > x_min and sections >= 2")
    return np.geomspace(lo, hi, int(sections))


def hybrid_grid(x_max: float, ratio: float = 2**0.25, discrete_up_to: int = 16) -> np.ndarray:
    """Pivots 1, 2, …, ``discrete_up_to`` (exact discrete sizes), then geometric with the given
    ``ratio`` (> 1) up to at least x_max [primaries]."""
    r = positive("ratio", ratio)
    if r <= 1.0:
        raise ValueError(f"ratio must be > 1, got {ratio!r}")
    nd = int(discrete_up_to)
    if nd < 1:
        raise ValueError("discrete_up_to must be >= 1")
    hi = positive("x_max", x_max)
    pts = list(np.arange(1.0, nd + 1.0))
    x = float(nd)
    while x < hi:
        x = max(x * r, x + 1.0)
        pts.append(x)
    return np.asarray(pts)


def check_grid(pivots: object) -> np.ndarray:
    """Pivots [primaries]: 1-D, finite, > 0, strictly increasing, at least 2."""
    x = np.asarray(pivots, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError("pivots must be a 1-D array of >= 2 sizes")
    if not np.all(np.isfinite(x)) or np.any(x <= 0) or np.any(np.diff(x) <= 0):
        raise ValueError("pivots must be finite, > 0 and strictly increasing")
    return x


def cell_edges(pivots: np.ndarray) -> np.ndarray:
    """Cell boundaries: geometric means between pivots, extended half a ratio outward."""
    x = np.asarray(pivots, dtype=float)
    mid = np.sqrt(x[1:] * x[:-1])
    first = x[0] ** 2 / mid[0]
    last = x[-1] ** 2 / mid[-1]
    return np.concatenate(([first], mid, [last]))


def discretize_density(
    density: Callable[[np.ndarray], np.ndarray], pivots: np.ndarray, v_max: float | None = None
) -> np.ndarray:
    """Number per pivot [1/m³] from a continuous number density f(v) [1/(m³ · primary)],
    conserving the number and the mass of each interval [x_i, x_{i+1}] by the fixed-pivot split
    (Gauss–Legendre, 16 nodes per interval, on a log scale). Mass below x_0 goes to x_0 with
    its mass conserved; beyond the last pivot up to ``v_max`` (default 10·x_{M−1}) to the last
    pivot likewise."""
    x = check_grid(pivots)
    g, wg = np.polynomial.legendre.leggauss(16)
    out = np.zeros(x.size)

    def integrate(a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
        la, lb = math.log(a), math.log(b)
        s = 0.5 * (lb - la) * g + 0.5 * (lb + la)
        v = np.exp(s)
        return v, 0.5 * (lb - la) * wg * v * np.asarray(density(v), dtype=float)

    for i in range(x.size - 1):
        v, w = integrate(x[i], x[i + 1])
        eta = (x[i + 1] - v) / (x[i + 1] - x[i])
        out[i] += float(w @ eta)
        out[i + 1] += float(w @ (1.0 - eta))
    v, w = integrate(x[0] * 1e-8, x[0])
    out[0] += float(w @ v) / x[0]
    vmax = 10 * x[-1] if v_max is None else v_max
    v, w = integrate(x[-1], vmax)
    out[-1] += float(w @ v) / x[-1]
    if np.any(out < 0) or not np.all(np.isfinite(out)):
        raise ValueError("density must be finite and >= 0 on the grid")
    return out


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SectionalSystem:
    """The fixed-pivot equations in the scaled variables of :class:`smolagg.pbe.PBESystem`:
    u = N/n_s (n_s = Σ x_i N_i(0)), s = t Γ_s n_s, the last state the primaries lost past the
    last pivot. Provides the protocol of :mod:`smolagg.solvers` (rhs, jacobian, …)."""

    kernel: np.ndarray  # Γ(x_i, x_j) [m³/s], (M, M)
    pivots: np.ndarray
    n_init: np.ndarray
    truncation: str = field(default="drop", init=False)
    n_scale: float = field(init=False)
    rate_scale: float = field(init=False)
    sizes: np.ndarray = field(init=False, repr=False)
    _maps: dict = field(init=False, repr=False)

    def __post_init__(self) -> None:
        x = check_grid(self.pivots)
        k = np.asarray(self.kernel, dtype=float)
        m = x.size
        if k.shape != (m, m) or not np.all(np.isfinite(k)) or np.any(k < 0):
            raise ValueError("kernel must give finite, non-negative values (M, M) on the pivots")
        if np.max(np.abs(k - k.T)) > 1e-12 * max(k.max(), 1e-300):
            raise ValueError("kernel must be symmetric, Γ(u, v) = Γ(v, u)")
        n_init = np.asarray(self.n_init, dtype=float)
        if n_init.shape != (m,) or np.any(n_init < 0) or not np.any(n_init > 0):
            raise ValueError(f"n_init must be >= 0 with shape ({m},) and not all zero")
        ns = float(x @ n_init)
        p = n_init / n_init.sum()
        rate = float(p @ k @ p)
        if not rate > 0:
            rate = float(k.max()) if k.max() > 0 else 1.0
        ks = k / rate
        jj, kk = np.triu_indices(m)
        v = x[jj] + x[kk]
        c = np.where(jj == kk, 0.5, 1.0) * ks[jj, kk]
        i = np.searchsorted(x, v, side="right") - 1  # x_i <= v < x_{i+1}
        inside = (i < m - 1) | (v == x[-1])
        lo = np.minimum(i, m - 2)
        eta = np.where(i < m - 1, (x[lo + 1] - v) / (x[lo + 1] - x[lo]), 1.0)
        # entries (target, weight, j, k): η to pivot i, 1 − η to i + 1 (pairs inside the grid)
        sel = inside
        tgt = np.concatenate((i[sel], i[sel] + 1))
        wgt = np.concatenate((eta[sel] * c[sel], (1.0 - eta[sel]) * c[sel]))
        pj = np.concatenate((jj[sel], jj[sel]))
        pk = np.concatenate((kk[sel], kk[sel]))
        keep = (wgt != 0.0) & (tgt < m)
        maps = {"tgt": tgt[keep], "w": wgt[keep], "j": pj[keep], "k": pk[keep]}
        # Jacobian scatter indices: d/du_j gives w u_k at (t, j); d/du_k gives w u_j at (t, k)
        maps["jac_idx"] = np.concatenate((maps["tgt"] * m + maps["j"], maps["tgt"] * m + maps["k"]))
        object.__setattr__(self, "kernel", k)
        object.__setattr__(self, "pivots", x)
        object.__setattr__(self, "n_init", n_init)
        object.__setattr__(self, "n_scale", ns)
        object.__setattr__(self, "rate_scale", rate)
        object.__setattr__(self, "sizes", x)
        object.__setattr__(self, "scaled_kernel", ks)
        object.__setattr__(self, "_maps", maps)

    @property
    def size_count(self) -> int:
        """M, the number of pivots."""
        return self.pivots.size

    @property
    def n_states(self) -> int:
        """M + 1 (the last state: primaries lost past the last pivot)."""
        return self.pivots.size + 1

    @property
    def time_scale(self) -> float:
        """1/(Γ_s n_s) [s]."""
        return 1.0 / (self.rate_scale * self.n_scale)

    def absolute_tolerance(self, atol: float) -> np.ndarray:
        """Per-state absolute tolerance: ``atol`` on the mass x_i u_i each pivot carries
        (atol/max(x_i, 1) on u_i), ``atol`` on the lost mass."""
        return np.r_[atol / np.maximum(self.pivots, 1.0), atol]

    def initial_state(self) -> np.ndarray:
        """Scaled y(0)."""
        return np.r_[self.n_init / self.n_scale, 0.0]

    def gain(self, u: np.ndarray) -> np.ndarray:
        """Fixed-pivot birth term (scaled)."""
        mp = self._maps
        return np.bincount(
            mp["tgt"], weights=mp["w"] * u[mp["j"]] * u[mp["k"]], minlength=self.size_count
        )

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out``."""
        m = self.size_count
        u = y[:m]
        du = self.gain(u) - u * (self.scaled_kernel @ u)  # type: ignore[attr-defined]
        out[:m] = du
        out[m] = -float(self.pivots @ du)

    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None:
        """Analytic dense Jacobian into ``out`` ((M + 1) × (M + 1))."""
        m = self.size_count
        u = np.asarray(y[:m])
        mp = self._maps
        k = self.scaled_kernel  # type: ignore[attr-defined]
        vals = np.concatenate((mp["w"] * u[mp["k"]], mp["w"] * u[mp["j"]]))
        block = np.bincount(mp["jac_idx"], weights=vals, minlength=m * m).reshape(m, m)
        block -= u[:, None] * k
        block[np.diag_indices(m)] -= k @ u
        out[:m, :m] = block
        out[:m, m] = 0.0
        out[m, :m] = -(self.pivots @ block)
        out[m, m] = 0.0

    def jvp(self, y: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        """J(y) v into ``out`` (through the dense Jacobian; M is small)."""
        jac = np.empty((self.n_states, self.n_states))
        self.jacobian(y, jac)
        out[:] = jac @ v

    def jacobian_diagonal(self, y: np.ndarray) -> np.ndarray:
        """diag J(y)."""
        jac = np.empty((self.n_states, self.n_states))
        self.jacobian(y, jac)
        return np.diag(jac).copy()

    def beyond(self, y: np.ndarray) -> np.ndarray:
        """Primaries lost past the last pivot (scaled)."""
        return np.atleast_2d(y)[:, self.size_count]

    def mass_defect(self, y: np.ndarray) -> np.ndarray:
        """1 − (Σ x_i u_i + lost)."""
        y = np.atleast_2d(y)
        return 1.0 - (y[:, : self.size_count] @ self.pivots + self.beyond(y))


@dataclass(frozen=True)
class SectionalResult:
    """Fixed-pivot solution at the output times.

    Attributes
    ----------
    t : [s] (nt,); pivots : sizes x_i [primaries] (M,); number : N_i(t) [1/m³] (nt, M)
    moments : M0, M1, M2 [1/m³] = Σ x_i^k N_i (nt, 3); n_scale : Σ x_i N_i(0) [1/m³]
    mass_defect, truncation_loss : as in :class:`smolagg.solvers.PBEResult`
    loss_time : when the loss past the last pivot passed 1 % [s], or None
    method, nfev, njev, wall_time, success, message, warnings : bookkeeping
    """

    t: np.ndarray
    pivots: np.ndarray
    number: np.ndarray
    moments: np.ndarray
    n_scale: float
    mass_defect: np.ndarray
    truncation_loss: np.ndarray
    loss_time: float | None
    method: str
    nfev: int
    njev: int
    wall_time: float
    success: bool
    message: str
    warnings: tuple[str, ...] = ()

    def per_log_size(self, sizes: object = None) -> np.ndarray:
        """dN/d ln v [1/m³] at ``sizes`` [primaries] (default: the pivots), (nt, len(sizes)).

        At the pivots it is N_i/Δln v_i with the cell widths of :func:`cell_edges`; elsewhere
        it is interpolated linearly in ln v (zero outside the cells).
        """
        edges = cell_edges(self.pivots)
        dens = self.number / np.diff(np.log(edges))
        if sizes is None:
            return dens
        s = np.asarray(sizes, dtype=float)
        if np.any(s <= 0):
            raise ValueError("sizes must be > 0")
        ls, lx = np.log(s), np.log(self.pivots)
        out = np.array([np.interp(ls, lx, row, left=0.0, right=0.0) for row in dens])
        return out


def solve_sectional(
    kernel: KernelFunction,
    pivots: object,
    t_eval: object,
    *,
    n0: float | None = None,
    n_init: object = None,
    density: Callable[[np.ndarray], np.ndarray] | None = None,
    method: str = "cvode",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    max_steps: int = DEFAULT_MAX_STEPS,
) -> SectionalResult:
    """Integrate the fixed-pivot equations.

    Parameters
    ----------
    kernel : Γ(u, v) [m³/s], a callable on (broadcast) arrays of sizes [primaries]
    pivots : increasing sizes [primaries] (:func:`geometric_grid`, :func:`hybrid_grid`)
    t_eval : output times [s]
    n0 : monodisperse start, n0 [1/m³] of primaries placed at a pivot x = 1 (must exist)
    n_init : or N_i(0) [1/m³] at the pivots
    density : or a continuous f(v) [1/(m³ · primary)], placed by :func:`discretize_density`
    method, rtol, atol, max_steps : as in :func:`smolagg.solvers.solve_pbe`
    """
    x = check_grid(pivots)
    t = check_output_times(t_eval)
    choice("method", method, METHODS)
    rtol = positive("rtol", rtol)
    atol = positive("atol", atol)
    given = [a is not None for a in (n0, n_init, density)]
    if sum(given) != 1:
        raise ValueError("give exactly one of n0, n_init, density")
    if n0 is not None:
        x0 = positive("n0", n0, "1/m^3")
        hit = np.flatnonzero(np.isclose(x, 1.0, rtol=1e-12, atol=0))
        if hit.size != 1:
            raise ValueError("a monodisperse start (n0) needs a pivot at size 1")
        start = np.zeros(x.size)
        start[hit[0]] = x0
    elif n_init is not None:
        start = np.asarray(n_init, dtype=float)
    else:
        start = discretize_density(density, x)  # type: ignore[arg-type]
    kmat = np.asarray(kernel(x[:, None], x[None, :]), dtype=float)
    kmat = np.broadcast_to(kmat, (x.size, x.size)).copy()
    system = SectionalSystem(kmat, x, start)
    solver = METHODS[method](system, rtol, atol, int(max_steps))  # type: ignore[arg-type]
    t0 = time.perf_counter()
    raw = solver.solve(t / system.time_scale)
    wall = time.perf_counter() - t0
    y = raw.y
    number = y[:, : x.size] * system.n_scale
    mom = np.stack([number @ x**p for p in (0, 1, 2)], axis=-1)
    loss_time = None if raw.s_loss is None else raw.s_loss * system.time_scale
    msgs = []
    if loss_time is not None:
        msg = (
            f"primaries lost past the last pivot x = {x[-1]:.4g} passed "
            f"{LOSS_WARNING_LEVEL:.0%} at t = {loss_time:.4g}: extend the grid"
        )
        msgs.append(msg)
        warnings.warn(msg, GelationWarning, stacklevel=2)
    if not raw.success:
        msgs.append(raw.message)
        warnings.warn(f"{method}: {raw.message}", AccuracyWarning, stacklevel=2)
    return SectionalResult(
        t=t,
        pivots=x,
        number=number,
        moments=mom,
        n_scale=system.n_scale,
        mass_defect=system.mass_defect(y),
        truncation_loss=system.beyond(y),
        loss_time=loss_time,
        method=method,
        nfev=raw.nfev,
        njev=raw.njev,
        wall_time=wall,
        success=raw.success,
        message=raw.message,
        warnings=tuple(msgs),
    )


def golovin_solution(v: object, tau: float, n0: float = 1.0, v0: float = 1.0) -> np.ndarray:
    """Exact number density f(v, t) [1/(m³ · primary)] for Γ = b (u + v) from the exponential
    start f(v, 0) = (n0/v0) e^{−v/v0} (Golovin 1963; Scott 1968), τ = b n0 v0 t:
    f = n0 (1 − T)/(v √T) e^{−(1+T) v/v0} I₁(2√T v/v0), T = 1 − e^{−τ}."""
    from scipy.special import i1e

    vv = np.asarray(v, dtype=float)
    if tau <= 0:
        return n0 / v0 * np.exp(-vv / v0)
    big_t = -math.expm1(-tau)
    z = 2.0 * math.sqrt(big_t) * vv / v0
    # I1(z) = i1e(z) e^{z}: combine the exponentials for large v
    return n0 * (1 - big_t) / (vv * math.sqrt(big_t)) * i1e(z) * np.exp(z - (1 + big_t) * vv / v0)
