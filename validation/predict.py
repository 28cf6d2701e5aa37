"""smolagg's prediction for a reference run, and the sticking probabilities it can use.

:func:`predict` solves Eq. (11) with Γ_a = ΘΓ (Eq. 12) for the run's scene (same Γ0, same
t = 0 with all particles primaries) and measures the result with the estimators of
:mod:`validation.metrics`. The Θ sources of :func:`theta_sources` are the options a user has:

* ``eq21-apriori``: Eq. (21) with the a-priori ⟨v_cn⟩ = (π/2)⟨|w_r|⟩ of the ZWW model (smolagg's
  default when nothing is measured);
* ``eq21-measured``: Eq. (21) with the DNS-DEM's measured ⟨v_cn⟩ (the paper's Ad_n, Eq. 20);
* ``dem-sticking``: the DNS-DEM's per-collision sticking fraction;
* ``eq16``: Θ inferred from the DNS-DEM's own κ(t) by Eq. (16), the best a constant Θ can do.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

from smolagg.calibration import load_kernel_calibration
from smolagg.design import NEGLIGIBLE_BREAKAGE, effective_kernel_ratio
from smolagg.inference import infer_theta
from smolagg.kernels import ZWWKernel
from smolagg.params import Scene
from smolagg.pbe import GelationWarning, solve_pbe
from smolagg.sticking import scene_sticking
from smolagg.sticking_headon import calibrated_head_on_theta
from smolagg.units import PAPER_UNITS
from validation.breakage_fit import BreakageTerm
from validation.collision_rates import monomer_kernel_history
from validation.metrics import (
    T_TRANSIENT,
    distribution_metrics,
    dns_metrics,
    max_abs_relative_error,
)
from validation.reference import ReferenceRun, load_run, smolagg_scene
from validation.transient import collision_clock

THETA_SOURCES = ("eq21-apriori", "eq21-measured", "headon-gamma", "dem-sticking", "eq16")
#: The paper's agglomerate structure (Eq. 13) and truncation size.
PAPER_CHI = 1.64
PAPER_FRACTAL_DIMENSION = 1.64
PAPER_SIZES = 50


@dataclass(frozen=True)
class KernelChoice:
    """A named ZWW kernel configuration: Eq. (13) structure and :class:`ZWWOptions` fields."""

    name: str = "a-priori"
    chi: float = PAPER_CHI
    fractal_dimension: float = PAPER_FRACTAL_DIMENSION
    options: tuple[tuple[str, Any], ...] = ()
    per_stokes: bool = False

    def kernel(self, scene: Scene) -> ZWWKernel:
        opts = dict(self.options)
        if self.per_stokes:
            try:  # the calibration's values at the scene's St_k
                opts |= load_kernel_calibration().options_for(scene)
            except ValueError:  # outside its range: the St_k = 5.8 values, an extrapolation
                pass
        return ZWWKernel.for_scene(
            scene, chi=self.chi, fractal_dimension=self.fractal_dimension, **opts
        )


def calibrated_kernel() -> KernelChoice:
    """The shipped DNS-DEM calibration (``smolagg/data/kernel_calibration.json``), at each
    scene's St_k."""
    cal = load_kernel_calibration()
    return KernelChoice(cal.name, options=tuple(sorted(cal.options.items())), per_stokes=True)


def ingredient_kernel() -> KernelChoice | None:
    """The ZWW kernel with the ghost runs' g11 and ⟨|w_r|⟩ (None if not calibrated)."""
    cal = load_kernel_calibration()
    if not cal.ingredient_options:
        return None
    opts = cal.ingredient_options
    return KernelChoice(
        "ghost-ingredients",
        options=tuple(
            (k, tuple(tuple(float(x) for x in row) for row in v) if isinstance(v, list) else v)
            for k, v in sorted(opts.items())
        ),
    )


def _kernels() -> dict[str, KernelChoice]:
    out = {"a-priori": KernelChoice(), "calibrated": calibrated_kernel()}
    ing = ingredient_kernel()
    if ing is not None:
        out["ghost-ingredients"] = ing
    return out


#: The kernels the validation compares, by name: the paper's a-priori ZWW kernel, the
#: DNS-DEM calibration of its monomer level and agglomerate collision radius, and (once ghost
#: runs are committed) the ZWW kernel on the ghost runs' measured g11 and ⟨|w_r|⟩.
KERNELS: dict[str, KernelChoice] = _kernels()


@dataclass(frozen=True)
class Prediction:
    """smolagg's answer for one run: metrics per output time, n(A)/n0, cost."""

    theta: float
    sizes: int
    kernel: str
    metrics: pd.DataFrame
    n_over_n0: np.ndarray
    run_time: float
    truncation_loss_end: float


def predict(
    scene: Scene,
    theta: float,
    times_T0: np.ndarray,
    *,
    sizes: int = PAPER_SIZES,
    kernel: KernelChoice = KernelChoice(),
    breakage: BreakageTerm | None = None,
    clock_T0: np.ndarray | None = None,
) -> Prediction:
    """Solve Eq. (11) with Γ_a = ΘΓ from monomers at t = 0 and measure at ``times_T0`` [T0];
    with ``breakage``, also the measured breakage of agglomerates (:mod:`smolagg.pbe.breakage`);
    with ``clock_T0``, the stationary solution at those times τ(t) [T0] instead of t (a kernel
    modulated in time, :mod:`validation.transient`). ``run_time`` [s] covers the kernel matrix,
    the solve and the estimators."""
    start = time.perf_counter()
    gamma = kernel.kernel(scene).matrix(int(sizes))
    n0 = scene.number_density
    solve_at = times_T0 if clock_T0 is None else clock_T0
    t_si = np.asarray(solve_at, dtype=float) * PAPER_UNITS.time
    with warnings.catch_warnings():
        # truncation losses are reported in the result, not raised
        warnings.simplefilter("ignore", GelationWarning)
        brk = None if breakage is None else breakage.breakage(gamma)
        res = solve_pbe(max(float(theta), 0.0) * gamma, n0, t_si, breakage=brk)
    x = res.n / n0
    frame = distribution_metrics(np.asarray(times_T0, dtype=float), x)
    frame["gamma_over_gamma0"] = effective_kernel_ratio(
        gamma, res.n, n0, scene.saffman_turner_kernel
    )
    elapsed = time.perf_counter() - start
    return Prediction(
        float(theta), int(sizes), kernel.name, frame, x, elapsed, float(res.truncation_loss[-1])
    )


def measured_mean_normal_velocity(run: ReferenceRun) -> float:
    """The run's ⟨v_cn⟩ [m/s] over its collisions between agglomerates (as dnsdem reports)."""
    return float(run.summary["mean_v_cn"]) * PAPER_UNITS.velocity


def theta_sources(
    run: ReferenceRun, kernel: KernelChoice = KernelChoice(), sizes: int = PAPER_SIZES
) -> dict[str, float]:
    """Θ for the run by each of :data:`THETA_SOURCES` (NaN where the run cannot give it).
    Memoised per (run folder, kernel, sizes): Eq. (16) costs a dense reference solve."""
    return dict(_theta_sources(run.path, kernel, int(sizes)))


@lru_cache(maxsize=64)
def _theta_sources(path, kernel: KernelChoice, sizes: int) -> tuple[tuple[str, float], ...]:
    run = load_run(path.name, path.parent)
    scene = smolagg_scene(run)
    out = {"eq21-apriori": float(scene_sticking(scene).theta)}
    if run.contact == "ghost":
        return tuple((out | {k: float("nan") for k in THETA_SOURCES[1:]}).items())
    out["eq21-measured"] = float(
        scene_sticking(scene, mean_normal_velocity=measured_mean_normal_velocity(run)).theta
    )
    out["headon-gamma"] = headon_gamma_theta(scene)
    out["dem-sticking"] = float(run.summary["sticking_fraction"])
    out["eq16"] = eq16_theta(run, kernel, sizes)
    return tuple(out.items())


def headon_gamma_theta(scene: Scene) -> float:
    """Θ of the calibrated model without a DNS
    (:func:`smolagg.sticking_headon.calibrated_head_on_theta`); NaN outside the calibration's
    range."""
    try:
        return calibrated_head_on_theta(scene)
    except ValueError:
        return float("nan")


def eq16_theta(
    run: ReferenceRun,
    kernel: KernelChoice = KernelChoice(),
    sizes: int = PAPER_SIZES,
    *,
    dns_clock: bool = False,
) -> float:
    """Θ of Eq. (16): the time average of the instantaneous Θ(t) read off the PBE κ(t; Θ) curves
    for the run's fitted κ(t), t = 1 … t_end; with ``dns_clock`` the curves are read at the
    DNS-DEM's collision clock τ(t) (:mod:`validation.transient`) instead of t."""
    d = dns_metrics(run)
    d = d[(d["t_T0"] > 0) & np.isfinite(d["kappa_fit"])]
    scene = smolagg_scene(run)
    g = kernel.kernel(scene).matrix(int(sizes))
    t = d["t_T0"].to_numpy()
    if dns_clock:
        t = collision_clock(monomer_kernel_history(run), t)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GelationWarning)
        inf = infer_theta(t * PAPER_UNITS.time, d["kappa_fit"].to_numpy(), g, scene.number_density)
    return float(inf.theta_mean)


def model_breakage(run: ReferenceRun) -> BreakageTerm | None:
    """The breakage the design call's calibrated model adds for the run's scene: the head-on
    law's β (:func:`smolagg.breakage.scene_breakage_efficiency`), None below
    :data:`smolagg.design.NEGLIGIBLE_BREAKAGE`."""
    from smolagg.breakage import scene_breakage_efficiency

    beta = scene_breakage_efficiency(smolagg_scene(run))
    return BreakageTerm(beta) if beta >= NEGLIGIBLE_BREAKAGE else None


def prediction_errors(
    run: ReferenceRun, kernel_name: str, theta_source: str, sizes: int = PAPER_SIZES
) -> dict:
    """smolagg against one run (``theta_source`` one of :data:`THETA_SOURCES`, optionally
    with ``+breakage``: the head-on breakage law as in the design call's calibrated model):
    the largest relative κ errors (Eq. 14 fit, from M0) over
    T_TRANSIENT ≤ t ≤ t_end, the agglomerated fraction's error at t_end, the mean Γ/Γ0 error
    over t > 1, and the prediction's run time [s]."""
    d = dns_metrics(run)
    t = d["t_T0"].to_numpy()
    kernel = KERNELS[kernel_name]
    source, _, extra = theta_source.partition("+")
    theta = theta_sources(run, kernel)[source]  # Θ of the paper's N = 50 reference
    if extra and extra != "breakage":
        raise ValueError(f"unknown addition {extra!r} to the Θ source {source!r}")
    breakage = model_breakage(run) if extra else None
    p = predict(smolagg_scene(run), theta, t, sizes=sizes, kernel=kernel, breakage=breakage)
    m = p.metrics
    win = t >= T_TRANSIENT
    g_dns = float(np.nanmean(d["gamma_over_gamma0"][t > 1]))
    return {
        "theta": theta,
        "err_kappa_fit": max_abs_relative_error(m["kappa_fit"][win], d["kappa_fit"][win]),
        "err_kappa_m0": max_abs_relative_error(m["kappa_m0"][win], d["kappa_m0"][win]),
        "err_agglomerated_end": float(
            m["in_agglomerates"].iloc[-1] / d["in_agglomerates"].iloc[-1] - 1.0
        ),
        "err_gamma": float(np.mean(m["gamma_over_gamma0"][t > 1]) / g_dns - 1.0),
        "smolagg_s": p.run_time,
    }
