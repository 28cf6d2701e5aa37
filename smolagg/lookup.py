"""Kernel lookup tables for design calls and for CFD codes that need Γ_a per cell.

A :class:`KernelTable` precomputes the agglomeration kernel Γ_a(i, j) = ΘΓ(i, j) (seed Eq. 12)
for sizes 1..N over a grid of Kolmogorov Stokes numbers St_k (log-spaced) and Re_λ, at fixed
structure (χ, D_f), Θ and kernel options, and answers vectorised look-ups of
(i, j, St_k, Re_λ): exact in the sizes, bilinear in (log St_k, log Re_λ) on log Γ_a.

What is held fixed along the grid (documented choice): the base scene's ε, ν and r_p, hence
its r_p/η; St_k is set by ρ_p and Re_λ by u′ (u′² = Re_λ(νε/15)^{1/2}); T_e keeps the base
scene's ratio T_e ε/u′². The table stores the dimensionless Γ_a/Γ0 with
Γ0 = (8πε/15ν)^{1/2}(2r_p)³, so a CFD cell with its own ε, ν gets Γ_a = (Γ_a/Γ0)·Γ0(ε, ν),
valid while its r_p/η is near the table's (stored in the metadata).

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

from smolagg._checks import in_closed_interval, positive
from smolagg.kernels import ZWWKernel, saffman_turner
from smolagg.params import Scene, Turbulence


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
        """
        from smolagg import __version__

        base = Scene.paper() if base is None else base
        n = int(sizes)
        if n < 1 or n != sizes:
            raise ValueError(f"sizes must be an integer >= 1, got {sizes!r}")
        in_closed_interval("theta", theta, 0.0, 1.0)
        st = _grid("stokes", stokes, 0.05, 100.0, 24)
        re = _grid("re_lambda", re_lambda, 30.0, 1000.0, 12)
        if theta == 0.0:
            raise ValueError("theta must be > 0 for a table of log-kernels (Θ = 0 means Γ_a = 0)")

        def ratio_matrix(s_k: float, r_l: float) -> np.ndarray:
            sc = scene_at(base, s_k, r_l)
            k = ZWWKernel.for_scene(sc, chi, fractal_dimension, response_time_model, **zww_options)
            return theta * k.matrix(n) / sc.saffman_turner_kernel

        log_ratio = np.empty((n, n, st.size, re.size))
        for a, s_k in enumerate(st):
            for b, r_l in enumerate(re):
                log_ratio[:, :, a, b] = np.log(ratio_matrix(s_k, r_l))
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
        }
        table = cls(st, re, log_ratio, meta)
        if check_error:
            cs = np.sqrt(st[:-1] * st[1:])
            cr = np.sqrt(re[:-1] * re[1:])
            errs = []
            for s_k in cs:
                for r_l in cr:
                    direct = ratio_matrix(s_k, r_l)
                    ii, jj = np.meshgrid(np.arange(1, n + 1), np.arange(1, n + 1), indexing="ij")
                    approx = table.ratio(ii, jj, s_k, r_l)
                    errs.append(np.abs(approx / direct - 1.0).ravel())
            e = np.concatenate(errs)
            meta["interpolation_error"] = {
                "max_relative": float(e.max()),
                "rms_relative": float(np.sqrt(np.mean(e**2))),
                "where": "all sizes at the centres of all (St_k, Re_lambda) cells",
            }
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

    def kernel(self, i, j, stokes, re_lambda, dissipation_rate=None, kinematic_viscosity=None):
        """Γ_a [m³/s] = (Γ_a/Γ0)·Γ0(ε, ν) with Γ0 = (8πε/15ν)^{1/2}(2r_p)³; ε [m²/s³] and
        ν [m²/s] default to the base scene's (arrays broadcast, for per-cell values)."""
        base = self.metadata["base_scene"]
        eps = base["dissipation_rate"] if dissipation_rate is None else dissipation_rate
        nu = base["kinematic_viscosity"] if kinematic_viscosity is None else kinematic_viscosity
        eps = np.asarray(eps, dtype=float)
        nu = np.asarray(nu, dtype=float)
        if np.any(eps <= 0) or np.any(nu <= 0):
            raise ValueError("dissipation_rate and kinematic_viscosity must be > 0")
        g0 = saffman_turner(2.0 * base["primary_radius"], 1.0, 1.0) * np.sqrt(eps / nu)
        return self.ratio(i, j, stokes, re_lambda) * g0

    # -- I/O ----------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write to ``.npz`` or ``.h5``/``.hdf5`` (by extension), with the metadata as JSON."""
        from smolagg.io import save_arrays

        return save_arrays(
            path,
            {"stokes": self.stokes, "re_lambda": self.re_lambda, "log_ratio": self.log_ratio},
            {"kind": "smolagg.KernelTable", **self.metadata},
        )

    @classmethod
    def load(cls, path: str | Path) -> KernelTable:
        """Read a table written by :meth:`save`."""
        from smolagg.io import load_arrays

        arrays, meta = load_arrays(path)
        if meta.get("kind") != "smolagg.KernelTable":
            raise ValueError(f"{path} does not hold a smolagg KernelTable")
        meta = {k: v for k, v in meta.items() if k != "kind"}
        return cls(arrays["stokes"], arrays["re_lambda"], arrays["log_ratio"], meta)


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
