"""Kernel lookup tables for design calls and for CFD codes that need Γ_a per cell.

A :class:`KernelTable` precomputes the agglomeration kernel Γ_a(i, j) = ΘΓ(i, j) (seed Eq. 12)
for sizes 1..N over a grid of Kolmogorov Stokes numbers St_k (log-spaced) and Re_λ, at fixed
structure (χ, D_f), Θ and kernel options, and answers vectorised look-ups of
(i, j, St_k, Re_λ): exact in the sizes, bilinear in (log St_k, log Re_λ) on log Γ_a.

What is held fixed along the grid (documented choice): the base scene's ε, ν and r_p, hence
its r_p/η; St_k is set by ρ_p and Re_λ by u′ (u′² = Re_λ(νε/15)^{1/2}); T_e keeps the base
scene's ratio T_e ε/u′². Build the table for the user's scene (``KernelTable.build(scene)``,
``smolagg table --scene``): the dimensionless Γ_a/Γ0 depends on r_p/η, so a table answers only
for its own particles. :meth:`KernelTable.kernel` returns Γ_a [m³/s] with
Γ0 = (8πε/15ν)^{1/2}(2r_p)³; a CFD cell with its own ε, ν is answered while its r_p/η is within
:data:`RP_ETA_TOLERANCE` of the table's, and refused otherwise, as is another particle radius.

File layout (HDF5; the same names in ``.npz``): datasets ``gamma_a`` (n_St, n_Re, N, N) Γ_a
[m³/s], ``stokes`` (n_St), ``re_lambda`` (n_Re), ``sizes`` (N), ``cell_error`` (n_St − 1,
n_Re − 1) and ``log_ratio`` (N, N, n_St, n_Re) = ln(Γ_a/Γ0), each with ``unit`` and
``description`` attributes; the scene and model as root attributes (``particle_radius_m``,
``gamma0_m3_per_s``, ``theta``, …) and the full metadata as JSON in ``metadata``.

The table states its interpolation error: after building, it evaluates the kernel directly
at the centres of all grid cells (the worst place for bilinear interpolation) and stores the
maximum and rms relative error.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smolagg._checks import boolean, in_closed_interval, integer, positive
from smolagg.kernels import ZWWKernel, saffman_turner
from smolagg.params import Scene, Turbulence

#: Relative difference of r_p/η between a look-up and the table above which it is refused.
RP_ETA_TOLERANCE = 0.02
#: Cell interpolation error above which a look-up is flagged (:class:`LookupAccuracyWarning`).
ACCURACY_TARGET = 0.02
#: Largest table held in memory [bytes] (N² n_St n_Re doubles, twice with the errors).
MAX_TABLE_BYTES = 2e9


class LookupAccuracyWarning(UserWarning):
    """A look-up fell in a grid cell whose measured interpolation error exceeds the target."""


def table_grid(
    name: str, low: float, high: float, per_decade: int, bounds: tuple[float, float]
) -> np.ndarray:
    """A log-spaced grid from ``low`` to ``high`` with ``per_decade`` points per decade; the
    range must lie within ``bounds``."""
    lo = positive(f"{name} low", low)
    hi = positive(f"{name} high", high)
    if not (bounds[0] <= lo < hi <= bounds[1]):
        raise ValueError(
            f"{name} must satisfy {bounds[0]:g} <= LOW < HIGH <= {bounds[1]:g}, got {lo:g} {hi:g}"
        )
    k = math.ceil(per_decade * math.log10(hi / lo)) + 1
    return np.geomspace(lo, hi, max(k, 2))


def scene_at(base: Scene, stokes: float, re_lambda: float) -> Scene:
    """The base scene at Kolmogorov Stokes number ``stokes`` and Taylor Reynolds number
    ``re_lambda``, holding ε, ν, r_p (so r_p/η) fixed: ρ_p from St_k, u′ from Re_λ, T_e with the
    base's ratio T_e ε/u′²."""
    st = positive("St_k", stokes)
    re = positive("re_lambda", re_lambda)
    t0 = base.turbulence
    te_ratio = t0.eddy_turnover_time / t0.u_rms_sq_over_epsilon
    t = Turbulence.from_re_lambda(re, t0.dissipation_rate, t0.kinematic_viscosity)
    t = dataclasses.replace(t, integral_time=te_ratio * t.u_rms_sq_over_epsilon)
    r_p = base.particles.radius
    rho_p = st * t.kolmogorov_time * 9.0 * base.fluid.dynamic_viscosity / (2.0 * r_p**2)
    return dataclasses.replace(
        base, turbulence=t, particles=dataclasses.replace(base.particles, density=rho_p)
    )


def _check_range(grid: np.ndarray, x: np.ndarray, name: str) -> None:
    lo, hi = grid[0] * (1 - 1e-12), grid[-1] * (1 + 1e-12)
    if not np.all(np.isfinite(x)) or np.any(x < lo) or np.any(x > hi):
        raise ValueError(f"{name} must be within the table range [{grid[0]:g}, {grid[-1]:g}]")


def _interval_weights(grid: np.ndarray, x: np.ndarray):
    """Lower index and weight for linear interpolation in log of ``grid`` at ``x``."""
    lg = np.log(grid)
    lx = np.log(x)
    k = np.clip(np.searchsorted(lg, lx, side="right") - 1, 0, grid.size - 2)
    return k, (lx - lg[k]) / (lg[k + 1] - lg[k])


def _ratio_matrix(
    base: Scene, s_k: float, r_l: float, n, theta, chi, fractal_dimension, rtm, options
) -> np.ndarray:
    """Θ Γ(i, j)/Γ0 for i, j ≤ n at (St_k, Re_λ) of the base scene."""
    sc = scene_at(base, s_k, r_l)
    k = ZWWKernel.for_scene(sc, chi, fractal_dimension, rtm, **options)
    return theta * k.matrix(n) / sc.saffman_turner_kernel


def _log_ratio_row(base: Scene, s_k: float, re: np.ndarray, model: tuple) -> np.ndarray:
    """ln(Θ Γ/Γ0) (n, n, len(re)) at one St_k: the unit of work of a table build."""
    return np.stack([np.log(_ratio_matrix(base, s_k, r_l, *model)) for r_l in re], axis=-1)


def _grid_rows(base, st, re, model, workers: int, scheduler: str | None):
    """Yield (St_k index, row) of the grid, here or as Dask tasks (in completion order)."""
    if workers == 0 and scheduler is None:
        for a, s_k in enumerate(st):
            yield a, _log_ratio_row(base, float(s_k), re, model)
        return
    from distributed import as_completed

    from smolagg.cluster import dask_client

    with dask_client(workers or None, scheduler) as client:
        futures = {
            client.submit(_log_ratio_row, base, float(s_k), re, model, pure=False): a
            for a, s_k in enumerate(st)
        }
        for future, row in as_completed(futures, with_results=True):
            yield futures[future], row


@dataclass(frozen=True)
class KernelTable:
    """Precomputed Γ_a(i, j)/Γ0 on sizes 1..N × St_k grid × Re_λ grid (see module docstring).

    Attributes
    ----------
    stokes : (nS,) St_k grid [-], log-spaced, increasing
    re_lambda : (nR,) Re_λ grid [-], increasing
    log_ratio : (N, N, nS, nR) log(Γ_a/Γ0); sizes outermost so that the four corners of a
        look-up are neighbours in memory
    metadata : parameters, kernel options, package version, r_p/η, Γ0, interpolation error
    """

    stokes: np.ndarray
    re_lambda: np.ndarray
    log_ratio: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)
    cell_error: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("stokes", "re_lambda"):
            g = np.asarray(getattr(self, name), dtype=float)
            if g.ndim != 1 or g.size < 2:
                raise ValueError(f"{name} grid must be 1-D with >= 2 points")
            if not np.all(np.isfinite(g)) or np.any(g <= 0) or np.any(np.diff(g) <= 0):
                raise ValueError(f"{name} grid must be finite, > 0 and strictly increasing")
            object.__setattr__(self, name, np.ascontiguousarray(g))
        t = np.asarray(self.log_ratio, dtype=float)
        shape = (self.stokes.size, self.re_lambda.size)
        if t.ndim != 4 or t.shape[0] != t.shape[1] or t.shape[2:] != shape:
            raise ValueError(
                f"log_ratio must have shape (N, N, {shape[0]}, {shape[1]}), got {t.shape}"
            )
        if not np.all(np.isfinite(t)):
            raise ValueError("log_ratio must be finite (a table with NaN or inf values)")
        object.__setattr__(self, "log_ratio", np.ascontiguousarray(t))
        if not isinstance(self.metadata, dict):
            raise ValueError("metadata must be a mapping")
        if self.cell_error is not None:
            e = np.asarray(self.cell_error, dtype=float)
            if e.shape != (shape[0] - 1, shape[1] - 1) or not np.all(np.isfinite(e)):
                raise ValueError("cell_error must be finite with one value per grid cell")
            object.__setattr__(self, "cell_error", e)

    @property
    def sizes(self) -> int:
        """N, the largest size in the table."""
        return int(self.log_ratio.shape[0])

    @property
    def interpolation_error(self) -> dict[str, float]:
        """Max and rms relative error of a look-up against direct evaluation at cell centres."""
        return dict(self.metadata.get("interpolation_error", {}))

    # -- build --------------------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        base: Scene | None = None,
        sizes: int = 50,
        stokes=None,
        re_lambda=None,
        theta: float = 1.0,
        chi: float = 1.64,
        fractal_dimension: float = 1.64,
        response_time_model: str = "mass-gyration",
        check_error: bool = True,
        progress: bool = False,
        workers: int = 0,
        scheduler: str | None = None,
        **zww_options: Any,
    ) -> KernelTable:
        """Evaluate the ZWW agglomeration kernel on the grid.

        Parameters
        ----------
        base : scene whose ε, ν, r_p, fluid and material are held (default ``Scene.paper()``)
        sizes : N ≥ 1
        stokes : St_k grid (default 0.05…100, 24 points per decade)
        re_lambda : Re_λ grid (default 30…1000, 12 per decade); the ZWW accelerative term needs
            Re_λ > ~21
        theta : Θ ∈ [0, 1] of Eq. (12)
        chi, fractal_dimension, response_time_model, zww_options : kernel model (see
            :class:`~smolagg.kernels.ZWWKernel`)
        check_error : measure the interpolation error at cell centres (default True)
        progress : show a tqdm bar over the grid points
        workers, scheduler : 0 and None (default) evaluate the grid here; otherwise each St_k
            row of the grid (all Re_λ) is one Dask task, on a local cluster of ``workers``
            processes or on the scheduler at ``scheduler`` (:func:`smolagg.cluster.
            dask_client`). The numbers are the same either way.
        """
        from tqdm.auto import tqdm

        from smolagg import __version__
        from smolagg.design import check_kernel_model

        base = Scene.paper() if base is None else base
        if not isinstance(base, Scene):
            raise ValueError("base must be a smolagg.params.Scene (or None for the paper's)")
        n = integer("sizes", sizes, 1)
        in_closed_interval("theta", theta, 0.0, 1.0)
        boolean("check_error", check_error)
        zww_options = check_kernel_model(chi, fractal_dimension, response_time_model, zww_options)
        st = _grid("stokes", stokes, 0.05, 100.0, 24)
        re = _grid("re_lambda", re_lambda, 30.0, 1000.0, 12)
        if np.any(st < 1e-3) or np.any(st > 1e3):
            raise ValueError("stokes grid must lie within [1e-3, 1e3]")
        if np.any(re < 21.0) or np.any(re > 1e4):
            raise ValueError(
                "re_lambda grid must lie within [21, 1e4] (the ZWW accelerative "
                "term needs Re_lambda > ~21)"
            )
        need = 8.0 * n * n * st.size * re.size
        if need > MAX_TABLE_BYTES:
            raise ValueError(
                f"a table of {n} sizes x {st.size} St_k x {re.size} Re_lambda needs "
                f"{need / 1e9:.3g} GB; at most {MAX_TABLE_BYTES / 1e9:g} GB (fewer sizes or "
                "grid points)"
            )
        if theta == 0.0:
            raise ValueError("theta must be > 0 for a table of log-kernels (Θ = 0 means Γ_a = 0)")

        if isinstance(workers, bool) or int(workers) != workers or workers < 0:
            raise ValueError(f"workers must be an integer >= 0, got {workers!r}")
        model = (n, theta, chi, fractal_dimension, response_time_model, zww_options)

        def ratio_matrix(s_k: float, r_l: float) -> np.ndarray:
            return _ratio_matrix(base, s_k, r_l, *model)

        log_ratio = np.empty((n, n, st.size, re.size))
        cells = (st.size - 1) * (re.size - 1) if check_error else 0
        bar = tqdm(total=st.size * re.size + cells, disable=not progress, desc="kernel table")
        for a, row in _grid_rows(base, st, re, model, workers, scheduler):
            log_ratio[:, :, a, :] = row
            bar.update(re.size)
        if not np.all(np.isfinite(log_ratio)):
            bar.close()
            raise ValueError("the kernel is not finite on this grid (check the scene and model)")
        t = base.turbulence
        kernel = ZWWKernel.for_scene(
            base, chi, fractal_dimension, response_time_model, **zww_options
        )
        meta = {
            "package": "smolagg",
            "version": __version__,
            "theta": theta,
            "kernel": {
                k: v
                for k, v in kernel.describe().items()
                if k not in ("particle_density", "u_rms", "re_lambda", "eddy_turnover_time")
            },
            "held_fixed": "epsilon, nu, r_p (so r_p/eta); St_k via rho_p; Re_lambda via u'; "
            "T_e with the base ratio T_e*eps/u'^2",
            "r_p_over_eta": base.particles.radius / t.kolmogorov_length,
            "te_ratio": t.eddy_turnover_time / t.u_rms_sq_over_epsilon,
            "gamma0_m3_per_s": base.saffman_turner_kernel,
            "base_scene": _scene_dict(base),
            "accuracy_target": ACCURACY_TARGET,
        }
        table = cls(st, re, log_ratio, meta)
        if check_error:
            cs = np.sqrt(st[:-1] * st[1:])
            cr = np.sqrt(re[:-1] * re[1:])
            errs = []
            cell = np.empty((cs.size, cr.size))
            ii, jj = np.meshgrid(np.arange(1, n + 1), np.arange(1, n + 1), indexing="ij")
            for a, s_k in enumerate(cs):
                for b, r_l in enumerate(cr):
                    direct = ratio_matrix(s_k, r_l)
                    approx = table.ratio(ii, jj, s_k, r_l)
                    e = np.abs(approx / direct - 1.0).ravel()
                    errs.append(e)
                    cell[a, b] = e.max()
                    bar.update(1)
            e = np.concatenate(errs)
            meta["interpolation_error"] = {
                "max_relative": float(e.max()),
                "rms_relative": float(np.sqrt(np.mean(e**2))),
                "where": "all sizes at the centres of all (St_k, Re_lambda) cells",
            }
            table = cls(st, re, log_ratio, meta, cell)
        bar.close()
        return table

    # -- look-ups -----------------------------------------------------------------------------
    def ratio(self, i, j, stokes, re_lambda, *, compiled: bool = True) -> np.ndarray:
        """Γ_a/Γ0 [-] at sizes (i, j) (integers 1..N) and (St_k, Re_λ) inside the grid;
        arguments broadcast. ``compiled=False`` uses the numpy reference path."""
        i, j, s, r = np.broadcast_arrays(
            np.asarray(i),
            np.asarray(j),
            np.asarray(stokes, dtype=float),
            np.asarray(re_lambda, dtype=float),
        )
        shape = i.shape
        n = self.sizes
        ii = np.asarray(i, dtype=np.int64).ravel()
        jj = np.asarray(j, dtype=np.int64).ravel()
        if (
            np.any(ii != i.ravel())
            or np.any(jj != j.ravel())
            or np.any((ii < 1) | (ii > n) | (jj < 1) | (jj > n))
        ):
            raise ValueError(f"sizes i, j must be integers in [1, {n}]")
        s = s.ravel()
        r = r.ravel()
        _check_range(self.stokes, s, "St_k")
        _check_range(self.re_lambda, r, "re_lambda")
        if compiled:
            from smolagg._kernels_numba import table_lookup

            out = table_lookup(
                self.log_ratio,
                np.log(self.stokes),
                np.log(self.re_lambda),
                ii,
                jj,
                np.log(s),
                np.log(r),
            )
            return out.reshape(shape)
        ks, ws = _interval_weights(self.stokes, s)
        kr, wr = _interval_weights(self.re_lambda, r)
        t = self.log_ratio
        f00 = t[ii - 1, jj - 1, ks, kr]
        f01 = t[ii - 1, jj - 1, ks, kr + 1]
        f10 = t[ii - 1, jj - 1, ks + 1, kr]
        f11 = t[ii - 1, jj - 1, ks + 1, kr + 1]
        v = (1 - ws) * ((1 - wr) * f00 + wr * f01) + ws * ((1 - wr) * f10 + wr * f11)
        return np.exp(v).reshape(shape)

    def cell_errors(self, stokes, re_lambda) -> np.ndarray:
        """Measured max relative interpolation error [-] of the grid cells holding the points
        (NaN when the table was built without ``check_error``)."""
        s = np.atleast_1d(np.asarray(stokes, dtype=float)).ravel()
        r = np.atleast_1d(np.asarray(re_lambda, dtype=float)).ravel()
        s, r = np.broadcast_arrays(s, r)
        _check_range(self.stokes, s, "St_k")
        _check_range(self.re_lambda, r, "re_lambda")
        if self.cell_error is None:
            return np.full(s.shape, np.nan)
        ks, _ = _interval_weights(self.stokes, s)
        kr, _ = _interval_weights(self.re_lambda, r)
        return self.cell_error[ks, kr]

    def kernel(
        self,
        i,
        j,
        stokes,
        re_lambda,
        dissipation_rate=None,
        kinematic_viscosity=None,
        *,
        particle_radius: float | None = None,
    ) -> np.ndarray:
        """Γ_a [m³/s] = (Γ_a/Γ0)·Γ0 with Γ0 = (8πε/15ν)^{1/2}(2r_p)³ and the table's r_p.

        ε [m²/s³] and ν [m²/s] default to the table's scene (arrays broadcast, for per-cell
        values). Refused (``ValueError``): a ``particle_radius`` [m] other than the table's,
        and cells whose r_p/η differs from the table's by more than :data:`RP_ETA_TOLERANCE`
        (the ratio Γ_a/Γ0 depends on r_p/η: build a table for that scene). Look-ups in cells
        whose measured interpolation error exceeds the target are flagged with a
        :class:`LookupAccuracyWarning`.
        """
        import warnings

        base = self.metadata["base_scene"]
        r_p = float(base["primary_radius"])
        if particle_radius is not None:
            rp = positive("particle_radius", particle_radius, "m")
            if abs(rp / r_p - 1.0) > 1e-9:
                raise ValueError(
                    f"this table is for particles of radius {r_p:g} m, not {rp:g} m: build a "
                    "table for that scene (KernelTable.build(scene) or smolagg table --scene)"
                )
        eps = base["dissipation_rate"] if dissipation_rate is None else dissipation_rate
        nu = base["kinematic_viscosity"] if kinematic_viscosity is None else kinematic_viscosity
        eps = np.asarray(eps, dtype=float)
        nu = np.asarray(nu, dtype=float)
        for name, v in (("dissipation_rate", eps), ("kinematic_viscosity", nu)):
            if not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise ValueError(f"{name} must be finite and > 0")
        eta = (nu**3 / eps) ** 0.25
        ratio_eta = r_p / eta
        table_ratio = float(self.metadata["r_p_over_eta"])
        off = np.abs(ratio_eta / table_ratio - 1.0)
        if np.any(off > RP_ETA_TOLERANCE):
            worst = float(np.max(np.atleast_1d(ratio_eta)[np.argmax(np.atleast_1d(off))]))
            raise ValueError(
                f"r_p/eta = {worst:.4g} differs from the table's {table_ratio:.4g} by more than "
                f"{RP_ETA_TOLERANCE:.0%}: Gamma/Gamma0 depends on r_p/eta, build a table for "
                "that scene"
            )
        errs = self.cell_errors(stokes, re_lambda)
        target = float(self.metadata.get("accuracy_target", ACCURACY_TARGET))
        if np.any(errs > target):
            warnings.warn(
                f"look-up in grid cells with interpolation error up to {np.nanmax(errs):.2%} "
                f"(> {target:.0%}): refine the grid there",
                LookupAccuracyWarning,
                stacklevel=2,
            )
        g0 = saffman_turner(2.0 * r_p, 1.0, 1.0) * np.sqrt(eps / nu)
        return self.ratio(i, j, stokes, re_lambda) * g0

    # -- I/O ----------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write to ``.npz`` or ``.h5``/``.hdf5`` (by extension) in the self-describing layout
        of the module docstring."""
        from smolagg.io import save_arrays

        g0 = float(self.metadata["gamma0_m3_per_s"])
        gamma = np.exp(np.transpose(self.log_ratio, (2, 3, 0, 1))) * g0
        base = self.metadata["base_scene"]
        arrays = {
            "gamma_a": gamma,
            "stokes": self.stokes,
            "re_lambda": self.re_lambda,
            "sizes": np.arange(1, self.sizes + 1),
            "log_ratio": self.log_ratio,
        }
        dattrs = {
            "gamma_a": {
                "unit": "m^3/s",
                "dimensions": "stokes, re_lambda, i, j",
                "description": "agglomeration kernel Gamma_a(i, j) = Theta Gamma(i, j) at the "
                "grid points; interpolate bilinearly in (ln St_k, ln Re_lambda) on ln Gamma_a",
            },
            "stokes": {"unit": "-", "description": "Kolmogorov Stokes number St_k of primaries"},
            "re_lambda": {"unit": "-", "description": "Taylor Reynolds number Re_lambda"},
            "sizes": {"unit": "primaries", "description": "agglomerate sizes i, j"},
            "log_ratio": {
                "unit": "-",
                "dimensions": "i, j, stokes, re_lambda",
                "description": "ln(Gamma_a/Gamma0), the table as smolagg holds it",
            },
        }
        if self.cell_error is not None:
            arrays["cell_error"] = self.cell_error
            dattrs["cell_error"] = {
                "unit": "-",
                "dimensions": "stokes cell, re_lambda cell",
                "description": "max relative interpolation error at the cell centre",
            }
        attrs = {
            "kind": "smolagg.KernelTable",
            "version": str(self.metadata.get("version", "")),
            "theta": float(self.metadata["theta"]),
            "gamma0_m3_per_s": g0,
            "r_p_over_eta": float(self.metadata["r_p_over_eta"]),
            "particle_radius_m": float(base["primary_radius"]),
            "dissipation_rate_m2_per_s3": float(base["dissipation_rate"]),
            "kinematic_viscosity_m2_per_s": float(base["kinematic_viscosity"]),
            "fluid_density_kg_per_m3": float(base["fluid_density"]),
            "interpolation_max_relative_error": float(
                self.interpolation_error.get("max_relative", math.nan)
            ),
        }
        return save_arrays(
            path,
            arrays,
            {"kind": "smolagg.KernelTable", **self.metadata},
            attributes=attrs,
            dataset_attributes=dattrs,
        )

    @classmethod
    def load(cls, path: str | Path) -> KernelTable:
        """Read a table written by :meth:`save`; a damaged, incomplete or inconsistent file
        (NaN values, a reversed grid, missing arrays) raises ``ValueError``."""
        from smolagg.io import load_arrays

        arrays, meta = load_arrays(path)
        if meta.get("kind") != "smolagg.KernelTable":
            raise ValueError(f"{path} does not hold a smolagg KernelTable")
        missing = sorted({"stokes", "re_lambda", "log_ratio"} - set(arrays))
        need = {"theta", "r_p_over_eta", "gamma0_m3_per_s", "base_scene"}
        missing += sorted(need - set(meta))
        if missing:
            raise ValueError(f"{path}: incomplete KernelTable, missing {', '.join(missing)}")
        meta = {k: v for k, v in meta.items() if k != "kind"}
        try:
            arrs = {k: np.asarray(arrays[k], dtype=float) for k in arrays if k != "sizes"}
        except (TypeError, ValueError):
            raise ValueError(f"{path}: the KernelTable arrays are not numeric") from None
        table = cls(
            arrs["stokes"], arrs["re_lambda"], arrs["log_ratio"], meta, arrs.get("cell_error")
        )
        if "gamma_a" in arrs:
            g = np.exp(np.transpose(table.log_ratio, (2, 3, 0, 1))) * meta["gamma0_m3_per_s"]
            if arrs["gamma_a"].shape != g.shape or not np.allclose(
                arrs["gamma_a"], g, rtol=1e-12, atol=0
            ):
                raise ValueError(f"{path}: gamma_a and log_ratio disagree (a damaged file)")
        return table


def _grid(name: str, values, lo: float, hi: float, per_decade: int) -> np.ndarray:
    if values is None:
        k = math.ceil(per_decade * math.log10(hi / lo)) + 1
        return np.geomspace(lo, hi, k)
    g = np.asarray(values, dtype=float).ravel()
    if g.size < 2 or np.any(~np.isfinite(g)) or np.any(g <= 0) or np.any(np.diff(g) <= 0):
        raise ValueError(f"{name} grid must have >= 2 positive, strictly increasing values")
    return g


def _scene_dict(scene: Scene) -> dict[str, Any]:
    t, p, f = scene.turbulence, scene.particles, scene.fluid
    return {
        "dissipation_rate": t.dissipation_rate,
        "kinematic_viscosity": t.kinematic_viscosity,
        "u_rms": t.u_rms,
        "integral_time": t.integral_time,
        "primary_radius": p.radius,
        "particle_density": p.density,
        "fluid_density": f.density,
        "dynamic_viscosity": f.dynamic_viscosity,
        "number_density": scene.number_density,
    }


def metadata_json(table: KernelTable) -> str:
    """The table's metadata as indented JSON (for reports)."""
    return json.dumps(table.metadata, indent=2, default=str)
