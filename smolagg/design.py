"""The engineering design call: from a scene to the agglomerate evolution (the main job).

``design_call(DesignInputs(...))`` builds the ZWW agglomeration kernel with gyration-radius
collision spheres (seed Eqs. 12, 13, 15), the sticking probability Θ(Ad_n) (Eqs. 20, 21, or a
given Θ), integrates the discrete Smoluchowski equation (Eq. 11) and reduces the result to
what a designer reads: κ(t) of the exponential scaling (Eq. 14), mean sizes, the fraction of
primaries in agglomerates, the paper's effective collision kernel Γ(t)/Γ0, Θ and its regime,
and the solver's bookkeeping (mass defect, truncation flux, error estimate, run time).

The paper's effective kernel (Sec. III A) counts collisions between primaries regardless of
outcome, Γ(t) = 2ṅ_c/n0²; in the PBE the collision rate is ṅ_c = ½ Σ_ij Γ(i, j) n_i n_j with
the *collision* kernel Γ (sticking or not), so Γ(t)/Γ0 = Σ_ij Γ(i, j) n_i n_j/(n0² Γ0).
"""

from __future__ import annotations

import dataclasses
import itertools
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from smolagg._checks import choice, in_closed_interval, positive
from smolagg.kernels import ZWWKernel, ZWWOptions
from smolagg.params import Fluid, Particles, Scene, Turbulence, from_mapping
from smolagg.units import PAPER_UNITS

#: The paper's output times for Fig. 4 in its time unit T0.
PAPER_SNAPSHOTS_T0 = (5.0, 10.0, 15.0, 20.0)
#: Fraction n/n0 below which the paper ignores the sparse tail in κ fits.
TAIL_CUTOFF = 3e-3


@dataclass(frozen=True)
class DesignInputs:
    """What a design call needs. Times in seconds, concentrations per m³ (SI).

    Parameters
    ----------
    scene : the physical scene (default ``Scene.paper()``: St_k = 5.8, Ad = 64)
    sizes : N, largest resolved agglomerate size (default 50, the paper's i_C)
    t_end : end time [s] (default 20 T0 = 2 ms, the paper's t = 20)
    n_times : number of output times on [0, t_end] (default 201)
    snapshot_times : times [s] at which size distributions are reported (default 5, 10, 15,
        20 T0)
    theta : sticking probability Θ ∈ [0, 1]; ``None`` (default) uses Eq. (21) with Ad_n from
        ``mean_normal_velocity`` (measured) or from the a-priori estimate
    mean_normal_velocity : measured ⟨v_cn⟩ [m/s] for Ad_n (Eq. 20), optional
    chi, fractal_dimension : structure of Eq. (13) [-]
    response_time_model : agglomerate response-time reading (:mod:`smolagg.fractal`)
    kernel_options : :class:`~smolagg.kernels.ZWWOptions` fields
    method, truncation, rtol, atol : PBE solver settings (:func:`smolagg.solvers.solve_pbe`)
    estimate_error : also solve at 10× tighter tolerance to estimate the error (default True)
    """

    scene: Scene = field(default_factory=Scene.paper)
    sizes: int = 50
    t_end: float = 20.0 * PAPER_UNITS.time
    n_times: int = 201
    snapshot_times: tuple[float, ...] = tuple(t * PAPER_UNITS.time for t in PAPER_SNAPSHOTS_T0)
    theta: float | None = None
    mean_normal_velocity: float | None = None
    chi: float = 1.64
    fractal_dimension: float = 1.64
    response_time_model: str = "mass-gyration"
    kernel_options: dict[str, Any] = field(default_factory=dict)
    method: str = "cvode"
    truncation: str = "drop"
    rtol: float = 1e-8
    atol: float = 1e-12
    estimate_error: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.scene, Scene):
            raise ValueError("scene must be a smolagg.params.Scene")
        if int(self.sizes) != self.sizes or self.sizes < 2:
            raise ValueError(f"sizes (N) must be an integer >= 2, got {self.sizes!r}")
        positive("t_end", self.t_end, "s")
        if int(self.n_times) != self.n_times or self.n_times < 2:
            raise ValueError(f"n_times must be an integer >= 2, got {self.n_times!r}")
        snaps = tuple(float(t) for t in self.snapshot_times)
        if any(not (0 < t <= self.t_end * (1 + 1e-12)) for t in snaps):
            raise ValueError("snapshot_times must lie in (0, t_end]")
        if any(b <= a for a, b in itertools.pairwise(snaps)):
            raise ValueError("snapshot_times must be strictly increasing")
        object.__setattr__(self, "snapshot_times", snaps)
        if self.theta is not None:
            in_closed_interval("theta", self.theta, 0.0, 1.0)
        if self.mean_normal_velocity is not None:
            positive("mean_normal_velocity", self.mean_normal_velocity, "m/s")
        choice("truncation", self.truncation, ("drop", "retain"))
        ZWWOptions(**self.kernel_options)  # validates the options early

    # -- builders -----------------------------------------------------------------------------
    @classmethod
    def paper(cls, St_k: float = 5.8, Ad: float = 64.0, **changes: Any) -> DesignInputs:
        """The paper's default scene and settings (N = 50, t ≤ 20 T0)."""
        return cls(scene=Scene.paper(St_k=St_k, Ad=Ad), **changes)

    @classmethod
    def from_toml(cls, path: str | Path) -> DesignInputs:
        """Read a scene file (SI units). Tables: ``[fluid]``, ``[particles]``,
        ``[turbulence]`` (``u_rms`` or ``re_lambda``), ``[scene]`` (``number_density``),
        ``[kernel]`` (structure and ZWW options), ``[run]`` (sizes, t_end, n_times,
        snapshot_times, theta, mean_normal_velocity, method, truncation, rtol, atol).
        Unknown tables or keys are errors."""
        p = Path(path)
        if not p.exists():
            raise ValueError(f"scene file not found: {p}")
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{p}: not valid TOML ({exc})") from None
        return cls.from_mapping(data)

    @classmethod
    def from_mapping(cls, data: dict[str, Any]) -> DesignInputs:
        """Build from the nested mapping of a scene file (see :meth:`from_toml`)."""
        known = {"fluid", "particles", "turbulence", "scene", "kernel", "run"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown table(s) in scene file: {', '.join(unknown)}")
        fluid = from_mapping(Fluid, data.get("fluid", {}))
        particles = from_mapping(Particles, data.get("particles", {}))
        t = dict(data.get("turbulence", {}))
        if "re_lambda" in t:
            if "u_rms" in t:
                raise ValueError("[turbulence]: give u_rms or re_lambda, not both")
            re = t.pop("re_lambda")
            extra = sorted(set(t) - {"dissipation_rate", "kinematic_viscosity", "integral_time"})
            if extra:
                raise ValueError(f"unknown parameter(s) for Turbulence: {', '.join(extra)}")
            t.setdefault("kinematic_viscosity", fluid.kinematic_viscosity)
            turbulence = Turbulence.from_re_lambda(re, **t)
        elif t:
            t.setdefault("kinematic_viscosity", fluid.kinematic_viscosity)
            turbulence = from_mapping(Turbulence, t)
        else:
            turbulence = Turbulence.paper()
        sc = dict(data.get("scene", {}))
        extra = sorted(set(sc) - {"number_density"})
        if extra:
            raise ValueError(f"unknown parameter(s) in [scene]: {', '.join(extra)}")
        scene = Scene(fluid, particles, turbulence, **sc)
        kernel = dict(data.get("kernel", {}))
        structure = {
            k: kernel.pop(k)
            for k in ("chi", "fractal_dimension", "response_time_model")
            if k in kernel
        }
        run = dict(data.get("run", {}))
        valid = {f.name for f in dataclasses.fields(cls)} - {"scene", "kernel_options"}
        valid -= {"chi", "fractal_dimension", "response_time_model"}
        extra = sorted(set(run) - valid)
        if extra:
            raise ValueError(f"unknown parameter(s) in [run]: {', '.join(extra)}")
        if "snapshot_times" in run:
            run["snapshot_times"] = tuple(run["snapshot_times"])
        return cls(scene=scene, kernel_options=kernel, **structure, **run)

    @classmethod
    def from_cli(cls, args: Any) -> DesignInputs:
        """From the ``smolagg run`` namespace: a scene file, or the paper preset with overrides
        (``--t-end`` in the paper's time unit T0)."""
        if args.scene is not None:
            if args.St is not None or args.Ad is not None:
                raise ValueError("--scene cannot be combined with --St/--Ad")
            base = cls.from_toml(args.scene)
        else:
            st = 5.8 if args.St is None else args.St
            ad = 64.0 if args.Ad is None else args.Ad
            base = cls.paper(St_k=st, Ad=ad)
        changes: dict[str, Any] = {"method": args.method}
        if args.sizes is not None:
            changes["sizes"] = args.sizes
        if args.t_end is not None:
            t_end = args.t_end * PAPER_UNITS.time
            changes["t_end"] = t_end
            changes["snapshot_times"] = tuple(t_end * f for f in (0.25, 0.5, 0.75, 1.0))
        if args.theta is not None:
            changes["theta"] = args.theta
        if args.v_cn is not None:
            changes["mean_normal_velocity"] = args.v_cn
        return dataclasses.replace(base, **changes)

    def kernel(self) -> ZWWKernel:
        """The ZWW collision kernel (no Θ) of these inputs."""
        return ZWWKernel.for_scene(
            self.scene,
            self.chi,
            self.fractal_dimension,
            self.response_time_model,
            **self.kernel_options,
        )


@dataclass(frozen=True)
class DesignResult:
    """Output of :func:`design_call`.

    Attributes
    ----------
    inputs : the :class:`DesignInputs`
    timeseries : DataFrame over time: t_s, t_T0, kappa, kappa_error (1σ), kappa_moment
        (:func:`kappa_from_number`), beta,
        fit_rms_log_residual, fit_points,
        mean_size, mass_mean_size, fraction_in_agglomerates, gamma_over_gamma0, theta, regime,
        mass_defect, truncation_loss, truncation_flux
    distributions : tidy DataFrame at the snapshot times: t_s, t_T0, size, n_over_n0, P, and
        the exponential fit n_fit_over_n0
    theta, regime, adhesion_normal, mean_normal_velocity : the sticking call (regime "given"
        when Θ was given)
    pbe : the solver's :class:`~smolagg.solvers.PBEResult`
    run_time : wall time of the whole call [s]
    """

    inputs: DesignInputs
    timeseries: pd.DataFrame
    distributions: pd.DataFrame
    theta: float
    regime: str
    adhesion_normal: float | None
    mean_normal_velocity: float | None
    pbe: Any
    run_time: float
    warnings: tuple[str, ...] = ()

    def headline(self) -> str:
        """One line for the terminal."""
        last = self.timeseries.iloc[-1]
        return (
            f"St_k = {self.inputs.scene.stokes:.3g}, Ad = {self.inputs.scene.adhesion:.3g}, "
            f"Theta = {self.theta:.3g} ({self.regime}); at t = {last.t_T0:.3g} T0: "
            f"kappa = {last.kappa:.3f}, {100 * last.fraction_in_agglomerates:.1f} % of "
            f"primaries in agglomerates, Gamma/Gamma0 = {last.gamma_over_gamma0:.3g}; "
            f"run time {self.run_time * 1e3:.0f} ms, error estimate {self.pbe.error_estimate:.1e}"
        )

    def write(
        self, out: str | Path, table_format: str = "csv", plots: bool = True
    ) -> dict[str, Path]:
        """Write the time series, distributions, plots and the Markdown summary into ``out``."""
        from smolagg.io import write_table, write_text

        choice("table_format", table_format, ("csv", "parquet"))
        d = Path(out)
        paths = {
            "timeseries": write_table(self.timeseries, d / f"timeseries.{table_format}"),
            "distributions": write_table(self.distributions, d / f"distributions.{table_format}"),
        }
        if plots:
            paths.update(_plots(self, d))
        paths["summary"] = write_text(summary_markdown(self, paths), d / "summary.md")
        return paths


# --------------------------------------------------------------------------------------------
def effective_kernel_ratio(kernel_matrix: np.ndarray, n: np.ndarray, n0: float, g0: float):
    """Γ(t)/Γ0 = Σ_ij Γ(i, j) n_i n_j/(n0² Γ0) [-] for rows n (nt, N) (module docstring)."""
    return np.einsum("ti,ij,tj->t", n, kernel_matrix, n) / (n0**2 * g0)


def kappa_from_number(m0_over_n0):
    """κ = −1/ln(1 − M0/n0) [-]: the κ of Eq. (14) with the same total number M0 = Σ n(A).

    For Eq. (14), Σ_A n(A)/n0 = β q/(1 − q) = 1 − q with q = e^{−1/κ}. Unlike the paper's
    least-squares fit (whose point set jumps when a size crosses the 0.3 % cut), it is smooth
    in time; where the two differ, the distribution departs from the exponential form.
    """
    x = np.clip(np.asarray(m0_over_n0, dtype=float), 0.0, 1.0)
    with np.errstate(divide="ignore"):
        return np.where(x < 1.0, -1.0 / np.log1p(-np.minimum(x, 1.0 - 1e-300)), 0.0)


def design_call(inputs: DesignInputs | None = None) -> DesignResult:
    """Predict the agglomerate evolution for ``inputs`` (default: the paper scene)."""
    from smolagg.distribution import exponential_distribution, fit_kappa_series
    from smolagg.solvers import solve_pbe
    from smolagg.sticking import (
        adhesion_normal,
        mean_normal_collision_velocity,
        sticking_probability,
    )

    inputs = DesignInputs() if inputs is None else inputs
    start = time.perf_counter()
    scene = inputs.scene
    kernel = inputs.kernel()
    if inputs.theta is None:
        v = inputs.mean_normal_velocity
        v = mean_normal_collision_velocity(scene, **inputs.kernel_options) if v is None else v
        ad_n = float(adhesion_normal(scene, v))
        st = sticking_probability(ad_n)
        theta, regime = float(st.theta), str(st.regime)
    else:
        v, ad_n = inputs.mean_normal_velocity, None
        theta, regime = float(inputs.theta), "given"
    gamma = kernel.matrix(inputs.sizes)
    n0 = scene.number_density
    times = np.unique(
        np.concatenate([np.linspace(0.0, inputs.t_end, inputs.n_times), inputs.snapshot_times])
    )
    pbe = solve_pbe(
        theta * gamma,
        n0,
        times,
        method=inputs.method,
        truncation=inputs.truncation,
        rtol=inputs.rtol,
        atol=inputs.atol,
        estimate_error=inputs.estimate_error,
    )
    n = pbe.n
    fits = fit_kappa_series(pbe.t, n, n0)
    g0 = scene.saffman_turner_kernel
    ts = pd.DataFrame(
        {
            "t_s": pbe.t,
            "t_T0": pbe.t / PAPER_UNITS.time,
            "kappa": fits.kappa,
            "kappa_error": fits.kappa_std,
            "kappa_moment": kappa_from_number(pbe.M0 / n0),
            "beta": fits.beta,
            "fit_rms_log_residual": fits.rms_log_residual,
            "fit_points": fits.n_points,
            "mean_size": pbe.M1 / np.where(pbe.M0 > 0, pbe.M0, np.nan),
            "mass_mean_size": pbe.M2 / np.where(pbe.M1 > 0, pbe.M1, np.nan),
            "fraction_in_agglomerates": 1.0 - n[:, 0] / n0,
            "gamma_over_gamma0": effective_kernel_ratio(gamma, n, n0, g0),
            "theta": theta,
            "regime": regime,
            "mass_defect": pbe.mass_defect,
            "truncation_loss": pbe.truncation_loss,
            "truncation_flux": pbe.truncation_flux,
        }
    )
    rows = []
    sizes = np.arange(1, inputs.sizes + 1)
    for t_snap in inputs.snapshot_times:
        k = int(np.argmin(np.abs(pbe.t - t_snap)))
        kappa = fits.kappa[k]
        fit = exponential_distribution(sizes, kappa) if kappa > 0 else np.full(sizes.size, np.nan)
        rows.append(
            pd.DataFrame(
                {
                    "t_s": pbe.t[k],
                    "t_T0": pbe.t[k] / PAPER_UNITS.time,
                    "size": sizes,
                    "n_over_n0": n[k] / n0,
                    "P": sizes * n[k] / n0,
                    "n_fit_over_n0": fit,
                }
            )
        )
    dist = pd.concat(rows, ignore_index=True)
    return DesignResult(
        inputs=inputs,
        timeseries=ts,
        distributions=dist,
        theta=theta,
        regime=regime,
        adhesion_normal=ad_n,
        mean_normal_velocity=v,
        pbe=pbe,
        run_time=time.perf_counter() - start,
        warnings=tuple(pbe.warnings),
    )


# --------------------------------------------------------------------------------------------
def _plots(result: DesignResult, out: Path) -> dict[str, Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    dist = result.distributions
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for (t, group), marker in zip(dist.groupby("t_T0"), "osx^dv", strict=False):
        line = ax.semilogy(
            group["size"], group["n_over_n0"], marker, ms=4, mfc="none", label=f"t = {t:.3g} T0"
        )[0]
        ax.semilogy(group["size"], group["n_fit_over_n0"], "-", color=line.get_color(), lw=1)
    ax.axhline(TAIL_CUTOFF, color="0.6", lw=0.8, ls=":", label="n/n0 = 0.3 % (fit cut-off)")
    ax.set_xlabel("agglomerate size A")
    ax.set_ylabel("n(A)/n0")
    ax.set_ylim(1e-6, 1.2)
    ax.set_xlim(0, min(result.inputs.sizes, 30) + 0.5)
    ax.set_title(f"PBE size distributions and Eq. (14) fits, Θ = {result.theta:.3g}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths["plot_distributions"] = out / "distributions.png"
    fig.savefig(paths["plot_distributions"], dpi=120)
    plt.close(fig)

    ts = result.timeseries
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(ts.t_T0, ts.kappa, "-", label="κ, Eq. (14) fit (n/n0 ≥ 0.3 %)")
    ax.fill_between(ts.t_T0, ts.kappa - ts.kappa_error, ts.kappa + ts.kappa_error, alpha=0.3)
    ax.plot(ts.t_T0, ts.kappa_moment, ":", color="C0", label="κ from M0 (same number)")
    ax.set_xlabel("t / T0 (paper time units, T0 = 0.1 ms)")
    ax.set_ylabel("κ")
    ax2 = ax.twinx()
    ax2.plot(ts.t_T0, ts.gamma_over_gamma0, "--", color="C1", label="Γ(t)/Γ0")
    ax2.set_ylabel("Γ(t)/Γ0", color="C1")
    ax.set_title("Scale parameter κ(t) and effective collision kernel")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    fig.tight_layout()
    paths["plot_kappa"] = out / "kappa.png"
    fig.savefig(paths["plot_kappa"], dpi=120)
    plt.close(fig)
    return paths


def summary_markdown(result: DesignResult, paths: dict[str, Path] | None = None) -> str:
    """A short Markdown report of a design call."""
    inp, sc, pbe = result.inputs, result.inputs.scene, result.pbe
    t = sc.turbulence
    lines = [
        "# smolagg design call",
        "",
        f"Scene: r_p = {sc.particles.radius * 1e6:.3g} µm, ρ_p = {sc.particles.density:.4g} "
        f"kg/m³, γ = {sc.particles.surface_energy:.4g} J/m², n0 = {sc.number_density:.4g} m⁻³ "
        f"(φ = {sc.volume_fraction:.3g}); ε = {t.dissipation_rate:.4g} m²/s³, "
        f"ν = {t.kinematic_viscosity:.3g} m²/s, u′ = {t.u_rms:.3g} m/s, "
        f"Re_λ = {t.re_lambda:.3g}.",
        f"St_k = {sc.stokes:.3g}, Ad = {sc.adhesion:.3g}, Γ0 = {sc.saffman_turner_kernel:.4g} "
        f"m³/s, monomer collision time 1/(n0Γ0) = {sc.collision_time * 1e3:.3g} ms.",
        "",
        "## Sticking and kernel",
        "",
    ]
    if result.regime == "given":
        lines.append(f"Θ = {result.theta:.4g} (given).")
    else:
        src = (
            "measured" if inp.mean_normal_velocity is not None else "a-priori (ZWW velocity model)"
        )
        lines.append(
            f"⟨v_cn⟩ = {result.mean_normal_velocity:.4g} m/s ({src}), Ad_n = "
            f"{result.adhesion_normal:.4g} → Θ = {result.theta:.4g}, regime: {result.regime} "
            "(Eq. 21)."
        )
    k = inp.kernel()
    g11 = k.options.g11_model
    lines += [
        f"ZWW kernel (Eq. 15) with R = R_g(i) + R_g(j), χ = {inp.chi}, D_f = "
        f"{inp.fractal_dimension} (Eq. 13), response time `{inp.response_time_model}`, "
        f"F_A = {k.options.accel_factor}, g11 `{g11}`, g12 `{k.options.g12_mode}`; "
        f"Γ(1,1)/Γ0 = {float(k(1, 1)) / sc.saffman_turner_kernel:.3g}.",
        "",
        "## Results",
        "",
        "| t [T0] | t [ms] | κ | mean size | in agglomerates | Γ(t)/Γ0 | truncation loss |",
        "|---|---|---|---|---|---|---|",
    ]
    ts = result.timeseries
    for t_snap in inp.snapshot_times:
        r = ts.iloc[int(np.argmin(np.abs(ts.t_s - t_snap)))]
        lines.append(
            f"| {r.t_T0:.3g} | {r.t_s * 1e3:.3g} | {r.kappa:.3f} ± {r.kappa_error:.3f} | "
            f"{r.mean_size:.3f} | {100 * r.fraction_in_agglomerates:.1f} % | "
            f"{r.gamma_over_gamma0:.3g} | {r.truncation_loss:.1e} |"
        )
    lines += [
        "",
        "## Accuracy and cost",
        "",
        f"Solver `{pbe.method}` (rtol {pbe.rtol:g}, atol {pbe.atol:g}), N = {inp.sizes}, "
        f"truncation `{pbe.truncation}`: {_steps(pbe.nsteps)}, {pbe.nfev} RHS and {pbe.njev} "
        f"Jacobian evaluations, integrator wall time {pbe.wall_time * 1e3:.2f} ms; whole call "
        f"{result.run_time * 1e3:.0f} ms.",
        f"Error estimate: {pbe.error_estimate:.2e} (max |n − n_ref|/n0, {pbe.error_method}); "
        f"max |mass defect| {np.max(np.abs(pbe.mass_defect)):.1e}; final truncation loss "
        f"{pbe.truncation_loss[-1]:.2e} of the primaries.",
    ]
    if pbe.gelation_suspected:
        lines.append(
            f"**Warning:** truncation loss passed 1 % at t = {pbe.loss_time * 1e3:.3g} ms "
            f"(M2 grew up to {pbe.second_moment_growth:.3g}×): the kernel gels and N = {inp.sizes} "
            "hides a growing mass flux; results after that time are truncation-dependent."
        )
    for w in result.warnings:
        if "truncation loss" not in w:
            lines.append(f"Warning: {w}")
    if paths:
        lines += ["", "## Files", ""]
        lines += [f"- {name}: `{Path(p).name}`" for name, p in paths.items() if name != "summary"]
        if "plot_distributions" in paths:
            lines += ["", "![n(A)/n0](distributions.png)", "", "![kappa](kappa.png)"]
    return "\n".join(lines) + "\n"


def _steps(n: int) -> str:
    return f"{n} steps" if n >= 0 else "steps not reported"
