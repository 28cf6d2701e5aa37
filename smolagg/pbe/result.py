"""The one result type of every population-balance solver, and the one place that warns.

:func:`make_result` turns an integrator's raw scaled solution into a :class:`PBEResult` and
issues :class:`GelationWarning` (the primaries beyond the resolved range passed
:data:`LOSS_WARNING_LEVEL`) and :class:`AccuracyWarning` (the integrator stopped early).

Distributions on any bins. A result knows the cells of its states (``edges``: A ± ½ for the
discrete sizes, the sections' boundaries for the sectional schemes). :meth:`PBEResult.bin_number`
and :meth:`PBEResult.bin_mass` integrate over bins the caller chooses: the cumulative number
(or mass) is known exactly at the cell edges and is interpolated monotonically (PCHIP) in
ln v in between, so bins that coincide with cell edges get the cells' exact sums, the bin
values are never negative and they add up to the totals.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from smolagg.pbe.system import PopulationSystem, moments

__all__ = [
    "LOSS_WARNING_LEVEL",
    "AccuracyWarning",
    "GelationWarning",
    "PBEResult",
    "RawSolution",
    "make_result",
]

log = logging.getLogger(__name__)

#: Truncation loss (fraction of the primaries) above which a result is flagged.
LOSS_WARNING_LEVEL: float = 0.01


class GelationWarning(UserWarning):
    """The truncation hides a growing mass flux (gelation or too small a size range): the size
    distribution past the reported time is not that of the untruncated equation."""


class AccuracyWarning(UserWarning):
    """An integrator stopped early or its result is not trustworthy."""


@dataclass(frozen=True)
class RawSolution:
    """What an integrator returns, in the scaled variables of the system."""

    s: np.ndarray
    y: np.ndarray
    nfev: int
    njev: int
    nsteps: int
    success: bool
    message: str
    s_loss: float | None  # scaled time when the beyond-range primaries pass LOSS_WARNING_LEVEL


@dataclass(frozen=True)
class PBEResult:
    """A population balance solved at the output times, with its bookkeeping.

    Attributes
    ----------
    t : output times [s], (nt,)
    n : number concentration per state n(t, i) [1/m³], (nt, M): per size A = 1..N for the
        discrete solvers (column 0 ↔ size 1), per section for the sectional ones
    sizes : the states' sizes x_i [primaries] (1..N, or the sections' pivots), (M,)
    edges : the states' cell boundaries [primaries], (M + 1,)
    n_scale : n_s = Σ x_i n_i(0) [1/m³] (= n0 for a monodisperse start)
    moments : M0, M1, M2 [1/m³] = Σ x_i^k n_i over the resolved states, (nt, 3)
    mass_defect : 1 − (M1 + primaries beyond the range)/n_s, the integrator's mass error [-]
    truncation : ``"drop"`` or ``"retain"``
    truncation_loss : primaries beyond the range as a fraction of n_s (lost for drop, in the
        overflow bin for retain) [-], (nt,)
    truncation_flux : rate at which primaries cross past the range [1/(m³ s)], (nt,)
    overflow_number : number density of the overflow bin [1/m³] (retain; zeros otherwise)
    loss_time : time at which truncation_loss passes 1 % [s], or None
    second_moment_growth : max_t M2(t)/M2(0) [-] over the resolved sizes (the peak: after
        gelation the resolved M2 falls as mass leaves the range)
    gelation_suspected : truncation_loss passed 1 % (see :class:`GelationWarning`)
    min_concentration : min n/n_s over all outputs [-] (tiny negatives are integration error)
    method, rtol, atol : integrator and tolerances (atol in units of n_s)
    nfev, njev, nsteps : right-hand-side and Jacobian evaluations, internal steps (−1: not
        reported by the integrator)
    wall_time : seconds spent in the integrator (set-up and the error-estimate solve excluded)
    error_estimate, error_method : max |n − n_ref|/n_s against a 10× tighter solve (NaN unless
        requested) and how it was obtained
    success, message : whether the integrator reached the last output time
    warnings : messages of the warnings issued
    time_scale : 1/(Γ_s n_s) [s], the collision time the solver scales with
    scheme : ``"discrete"``, ``"fixed-pivot"``, ``"cell-average"``, ``"three-moment"`` or
        ``"low-rank"``
    setup_time : seconds spent building the system (kernel tables, low-rank factors)
    max_order : the BDF order limit used (None: not a BDF method)
    rank, kernel_rel_error, nfft, fft_backend : low-rank solver only (rank of the kernel, its
        measured max relative error, FFTs done, FFT library)
    """

    t: np.ndarray
    n: np.ndarray
    sizes: np.ndarray
    n_scale: float
    moments: np.ndarray
    mass_defect: np.ndarray
    truncation: str
    truncation_loss: np.ndarray
    truncation_flux: np.ndarray
    overflow_number: np.ndarray
    loss_time: float | None
    second_moment_growth: float
    gelation_suspected: bool
    min_concentration: float
    method: str
    rtol: float
    atol: float
    nfev: int
    njev: int
    nsteps: int
    wall_time: float
    error_estimate: float
    error_method: str
    success: bool
    message: str
    warnings: tuple[str, ...] = field(default=())
    time_scale: float = math.nan
    edges: np.ndarray | None = None
    scheme: str = "discrete"
    setup_time: float = 0.0
    max_order: int | None = None
    rank: int | None = None
    kernel_rel_error: float = math.nan
    nfft: int = 0
    fft_backend: str = ""

    @property
    def M0(self) -> np.ndarray:
        """Σ n_i [1/m³]."""
        return self.moments[:, 0]

    @property
    def M1(self) -> np.ndarray:
        """Σ x_i n_i [1/m³] over the resolved states."""
        return self.moments[:, 1]

    @property
    def M2(self) -> np.ndarray:
        """Σ x_i² n_i [1/m³] over the resolved states."""
        return self.moments[:, 2]

    @property
    def size_count(self) -> int:
        """Number of resolved states (N or the number of sections)."""
        return self.sizes.size

    @property
    def number(self) -> np.ndarray:
        """n [1/m³] (the sectional solvers' name: number per section)."""
        return self.n

    @property
    def pivots(self) -> np.ndarray:
        """The states' sizes [primaries] (the sectional solvers' name)."""
        return self.sizes

    @property
    def integrator(self) -> str:
        """The integrator's name (= ``method``)."""
        return self.method

    def _cell_edges(self) -> np.ndarray:
        if self.edges is not None:
            return self.edges
        return np.r_[self.sizes - 0.5, self.sizes[-1] + 0.5]

    def per_log_size(self, sizes: object = None) -> np.ndarray:
        """dN/d ln v [1/m³] at ``sizes`` [primaries] (default: the states' sizes), (nt, k).

        At the states' sizes it is n_i/Δln v_i with the widths of the cells; elsewhere it is
        interpolated linearly in ln v (zero outside the cells)."""
        dens = self.n / np.diff(np.log(self._cell_edges()))
        if sizes is None:
            return dens
        s = np.asarray(sizes, dtype=float)
        if np.any(s <= 0):
            raise ValueError("sizes must be > 0 [primaries]")
        ls, lx = np.log(s), np.log(self.sizes)
        return np.array([np.interp(ls, lx, row, left=0.0, right=0.0) for row in dens])

    def _binned(self, per_state: np.ndarray, bin_edges: object) -> np.ndarray:
        b = np.asarray(bin_edges, dtype=float)
        if b.ndim != 1 or b.size < 2 or np.any(b <= 0) or np.any(np.diff(b) <= 0):
            raise ValueError("bin_edges must be > 0 and strictly increasing [primaries], >= 2")
        e = np.log(self._cell_edges())
        lb = np.clip(np.log(b), e[0], e[-1])
        out = np.empty((per_state.shape[0], b.size - 1))
        for k, row in enumerate(per_state):
            row = np.where(np.isfinite(row), np.maximum(row, 0.0), 0.0)
            cum = PchipInterpolator(e, np.r_[0.0, np.cumsum(row)])(lb)
            out[k] = np.diff(cum)
        return out

    def bin_number(self, bin_edges: object) -> np.ndarray:
        """Number concentration [1/m³] in each bin [b_k, b_{k+1}) of sizes [primaries],
        (nt, len(bin_edges) − 1); see the module docstring."""
        return self._binned(self.n, bin_edges)

    def bin_mass(self, bin_edges: object) -> np.ndarray:
        """Primaries' concentration [1/m³] in each bin of sizes [primaries] (mass in units of
        the primary's mass), (nt, len(bin_edges) − 1)."""
        return self._binned(self.n * self.sizes, bin_edges)

    def mass_per_log_radius(self, bin_edges: object) -> np.ndarray:
        """Mass density per log radius, dM/d ln R [1/m³] (primaries per m³ per unit ln R with
        R ∝ v^{1/3}), averaged over each bin of sizes [primaries]: bin_mass/Δln R."""
        b = np.asarray(bin_edges, dtype=float)
        return self.bin_mass(b) / (np.diff(np.log(b)) / 3.0)


def make_result(
    system: PopulationSystem,
    t: np.ndarray,
    raw: RawSolution,
    method: str,
    rtol: float,
    atol: float,
    wall: float,
    *,
    error_estimate: float = math.nan,
    error_method: str = "not requested (estimate_error=False)",
    stacklevel: int = 3,
    **extra: object,
) -> PBEResult:
    """Build the :class:`PBEResult` of ``raw`` and issue the gelation and accuracy warnings
    (``stacklevel`` points them at the user's call). ``extra``: further result fields."""
    m = system.size_count
    ns = system.n_scale
    y = raw.y
    n = y[:, :m] * ns
    sizes = np.asarray(system.sizes, dtype=float)
    mom = moments(n, sizes=sizes)
    beyond = system.beyond(y)
    flux = np.full(t.size, np.nan)
    rate_unit = ns / system.time_scale
    last = system.n_states - 1
    out = np.empty(system.n_states)
    for i in range(t.size):
        if np.all(np.isfinite(y[i])):
            system.rhs(y[i], out)
            flux[i] = out[last] * rate_unit
    truncation = getattr(system, "truncation", "drop")
    overflow = y[:, m] * ns if truncation == "retain" else np.zeros(t.size)
    # Peak, not final, growth: past gelation the resolved M2 falls as mass leaves the range.
    finite = np.isfinite(mom[:, 2])
    m2_peak = float(np.max(mom[finite, 2])) if np.any(finite) else math.nan
    m2_growth = m2_peak / mom[0, 2] if mom[0, 2] > 0 else math.nan
    loss_time = None if raw.s_loss is None else float(raw.s_loss * system.time_scale)
    collision_time = float(getattr(system, "collision_time", system.time_scale))
    msgs: list[str] = []
    if loss_time is not None:
        msg = (
            f"primaries {system.loss_phrase} passed {LOSS_WARNING_LEVEL:.0%} at "
            f"t = {loss_time:.4g} (= {loss_time / collision_time:.4g} collision times "
            f"1/(Γ_s n_s)); at "
            f"t_end = {t[-1]:.4g} they are {np.nanmax(beyond):.2%}, and M2 grew up to "
            f"{m2_growth:.4g}x its value at t = {t[0]:.4g}: past that time the result is not the "
            "untruncated Eq. (11)'s (gelation, or the size range is too small)"
        )
        msgs.append(msg)
        warnings.warn(msg, GelationWarning, stacklevel=stacklevel)
    if not raw.success:
        msgs.append(raw.message)
        warnings.warn(f"{method}: {raw.message}", AccuracyWarning, stacklevel=stacklevel)
    log.debug("%s %s M=%d: %d steps, %d fev, %.3g s", method, m, raw.nsteps, raw.nfev, wall)
    finite_y = np.isfinite(y[:, :m])
    return PBEResult(
        t=t,
        n=n,
        sizes=sizes.copy(),
        n_scale=ns,
        moments=mom,
        mass_defect=system.mass_defect(y),
        truncation=truncation,
        truncation_loss=beyond,
        truncation_flux=flux,
        overflow_number=overflow,
        loss_time=loss_time,
        second_moment_growth=m2_growth,
        gelation_suspected=loss_time is not None,
        min_concentration=float(np.min(y[:, :m][finite_y])) if finite_y.any() else math.nan,
        method=method,
        rtol=rtol,
        atol=atol,
        nfev=raw.nfev,
        njev=raw.njev,
        nsteps=raw.nsteps,
        wall_time=wall,
        error_estimate=error_estimate,
        error_method=error_method,
        success=raw.success,
        message=raw.message,
        warnings=tuple(msgs),
        time_scale=collision_time,
        **extra,  # type: ignore[arg-type]
    )
