"""Sticking probability Θ from a κ(t) series, seed Eq. (16) and Sec. III D.

The agglomeration kernel is Γ_a = ΘΓ (seed Eq. 12). For a constant Θ it only rescales time:
n(t; Θ) = n(Θt; 1), hence κ(t; Θ) = κ(Θt; 1). So one solve of Eq. (11) at Θ = 1 on a dense
time grid (the *reference* κ_1(s), s ∈ [0, Θ_max t_max]) serves every inversion:

* instantaneous Θ(t_k): solve κ_1(Θ t_k) = κ_k for Θ (κ_1 increases with s, so the root is
  unique), with σ_Θ = σ_κ/(t_k κ_1'(Θ t_k)) when κ uncertainties are given;
* time average, Eq. (16): Θ̄ = (1/T) ∫ Θ(t) dt by the trapezoid rule over the data times;
* one Θ for the whole series: min_Θ Σ_k ((κ_k − κ_1(Θ t_k))/σ_k)², with a Gauss–Newton
  standard error and, on request, a residual bootstrap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq, least_squares

from smolagg._checks import choice, positive
from smolagg.distribution import PAPER_THRESHOLD, fit_kappa_series
from smolagg.solvers import DEFAULT_ATOL, solve_pbe


@dataclass(frozen=True)
class KappaReference:
    """κ(t; Θ = 1) on a dense grid: the curve every Θ is read off.

    Attributes
    ----------
    t : times [s] (Θ = 1), (m,)
    kappa : κ_1(t) [-], made non-decreasing (``max_decrease`` records by how much it was not)
    max_decrease : the largest drop of the raw fitted κ between grid points [-] (0 when the
        raw curve is monotone; fits may jump slightly when a size crosses the 0.3 % cut)
    truncation_loss_end : fraction of the primaries past N at the last grid time [-]
    """

    t: np.ndarray
    kappa: np.ndarray
    max_decrease: float
    truncation_loss_end: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "_interp", PchipInterpolator(self.t, self.kappa))

    def __call__(self, t: object) -> np.ndarray:
        """κ_1(t) [-] by monotone cubic interpolation."""
        return self._interp(np.asarray(t, dtype=float))  # type: ignore[attr-defined]

    def slope(self, t: object) -> np.ndarray:
        """dκ_1/dt [1/s]."""
        return self._interp.derivative()(np.asarray(t, dtype=float))  # type: ignore[attr-defined]


def kappa_reference(
    kernel_matrix: object,
    n0: float,
    t_max: float,
    *,
    n_grid: int = 400,
    threshold: float = PAPER_THRESHOLD,
    method: str = "cvode",
    truncation: str = "drop",
    rtol: float = 1e-8,
    atol: float = DEFAULT_ATOL,
) -> KappaReference:
    """Solve Eq. (11) once with Γ_a = Γ (Θ = 1) [m³/s] from n(1) = n0 [1/m³] to ``t_max`` [s]
    and fit κ (seed Eq. 14) at ``n_grid`` times. GelationWarnings of the solve pass through."""
    tm = positive("t_max", t_max, "s")
    if int(n_grid) < 8:
        raise ValueError(f"n_grid must be >= 8, got {n_grid!r}")
    t = np.linspace(0.0, tm, int(n_grid))
    res = solve_pbe(
        kernel_matrix, n0, t, method=method, truncation=truncation, rtol=rtol, atol=atol
    )
    series = fit_kappa_series(res.t, res.n, res.n_scale, threshold=threshold)
    k = series.kappa
    if np.any(~np.isfinite(k)):
        raise ValueError("κ could not be fitted on the whole reference grid (NaN)")
    drops = -np.diff(k)
    mono = np.maximum.accumulate(k)
    # strictly increasing for the inversion: lift flat stretches by a negligible ramp
    mono = mono + 1e-12 * (1.0 + mono.max()) * np.arange(mono.size) / mono.size
    return KappaReference(
        t=t,
        kappa=mono,
        max_decrease=float(max(drops.max(), 0.0)),
        truncation_loss_end=float(res.truncation_loss[-1]),
    )


@dataclass(frozen=True)
class ThetaInference:
    """Θ inferred from κ(t). Arrays (m,) over the data points with t > 0.

    Attributes
    ----------
    t, kappa, kappa_std : the data [s], [-], [-] (kappa_std NaN when not given)
    theta_t, theta_t_std : instantaneous Θ(t_k) and its σ (propagated from kappa_std, else NaN)
    in_range : False where κ_k lies above κ_1(Θ_max t_k) (Θ clipped to Θ_max) or below κ_1(0)
    theta_mean, theta_mean_std : Eq. (16), (1/T)∫Θ dt over [t_1, t_m] by trapezoids; σ
        propagated from theta_t_std, or without κ uncertainties the weighted scatter
        sqrt(Σ w_k² (Θ_k − Θ̄)²)/T
    theta_fit, theta_fit_std : least-squares Θ for the whole series and its Gauss–Newton σ
        (from kappa_std, or from the residual scatter without them)
    theta_fit_interval : (16 %, 84 %) residual-bootstrap percentiles, or None
    fit_rms : RMS of κ_k − κ_1(Θ_fit t_k) [-]
    theta_max : upper bound of Θ searched
    reference : the Θ = 1 curve used
    """

    t: np.ndarray
    kappa: np.ndarray
    kappa_std: np.ndarray
    theta_t: np.ndarray
    theta_t_std: np.ndarray
    in_range: np.ndarray
    theta_mean: float
    theta_mean_std: float
    theta_fit: float
    theta_fit_std: float
    theta_fit_interval: tuple[float, float] | None
    fit_rms: float
    theta_max: float
    reference: KappaReference


def infer_theta(
    t: object,
    kappa: object,
    kernel_matrix: object = None,
    n0: float | None = None,
    *,
    kappa_std: object = None,
    reference: KappaReference | None = None,
    theta_max: float = 1.0,
    n_bootstrap: int = 0,
    seed: int = 0,
    n_grid: int = 400,
    threshold: float = PAPER_THRESHOLD,
) -> ThetaInference:
    """Invert κ(t; Θ) for Θ (seed Eq. 16 and its least-squares counterpart).

    Parameters
    ----------
    t : data times [s] (>= 0, increasing); t = 0 points carry no information and are dropped
    kappa : κ(t_k) [-] (e.g. from DNS-DEM via :func:`smolagg.distribution.fit_kappa`)
    kernel_matrix, n0 : the Θ = 1 kernel Γ [m³/s] (N×N) and n0 [1/m³]; or give ``reference``
    kappa_std : 1σ of κ_k [-] (optional; weights the fit and gives propagated σ)
    theta_max : largest Θ considered (1 = hit and stick)
    n_bootstrap : residual-bootstrap resamples for ``theta_fit_interval`` (0: none)
    """
    tt = np.asarray(t, dtype=float).ravel()
    kk = np.asarray(kappa, dtype=float).ravel()
    if tt.shape != kk.shape or tt.size == 0:
        raise ValueError(f"t and kappa must be 1-D of equal length, got {tt.shape}, {kk.shape}")
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(kk))):
        raise ValueError("t and kappa must be finite")
    if np.any(tt < 0) or np.any(np.diff(tt) <= 0):
        raise ValueError("t must be >= 0 and strictly increasing")
    if np.any(kk < 0):
        raise ValueError("kappa must be >= 0")
    ks = None
    if kappa_std is not None:
        ks = np.broadcast_to(np.asarray(kappa_std, dtype=float), kk.shape).copy()
        if np.any(~(ks > 0)):
            raise ValueError("kappa_std must be > 0")
    th_max = positive("theta_max", theta_max)
    keep = tt > 0
    if keep.sum() < 1:
        raise ValueError("need at least one data point with t > 0")
    tt, kk = tt[keep], kk[keep]
    ks = ks[keep] if ks is not None else None
    if reference is None:
        if kernel_matrix is None or n0 is None:
            raise ValueError("give kernel_matrix and n0, or a reference")
        reference = kappa_reference(
            kernel_matrix, n0, th_max * tt[-1], n_grid=n_grid, threshold=threshold
        )
    elif reference.t[-1] < th_max * tt[-1] * (1 - 1e-12):
        raise ValueError(
            f"reference ends at t = {reference.t[-1]:g} s; it must reach theta_max * t_max = "
            f"{th_max * tt[-1]:g} s"
        )
    ref = reference

    # --- instantaneous Θ(t_k) -------------------------------------------------------------
    theta = np.empty(tt.size)
    ok = np.ones(tt.size, dtype=bool)
    for i, (ti, ki) in enumerate(zip(tt, kk, strict=True)):
        lo, hi = float(ref(0.0)), float(ref(th_max * ti))
        tol = 1e-6 * max(hi, 1e-300)  # data on the bound within 1e-6 count as in range
        if ki <= lo:
            theta[i], ok[i] = 0.0, ki >= lo - tol
        elif ki >= hi:
            theta[i], ok[i] = th_max, ki <= hi + tol
        else:
            theta[i] = brentq(lambda th, ti=ti, ki=ki: float(ref(th * ti)) - ki, 0.0, th_max)
    slope = ref.slope(theta * tt) * tt  # dκ/dΘ at each point
    with np.errstate(divide="ignore", invalid="ignore"):
        theta_std = ks / slope if ks is not None else np.full(tt.size, math.nan)

    # --- Eq. (16): time average -----------------------------------------------------------
    if tt.size == 1:
        mean = float(theta[0])
        w = np.array([1.0])
        span = 1.0
    else:
        span = float(tt[-1] - tt[0])
        w = np.zeros(tt.size)
        dt = np.diff(tt)
        w[:-1] += 0.5 * dt
        w[1:] += 0.5 * dt
        mean = float(w @ theta / span)
    if ks is not None:
        mean_std = float(math.sqrt(np.sum((w * theta_std) ** 2)) / span)
    else:
        mean_std = float(math.sqrt(np.sum((w * (theta - mean)) ** 2)) / span)

    # --- one Θ for the series by least squares ----------------------------------------------
    wts = 1.0 / ks if ks is not None else np.ones(tt.size)

    def fit(data: np.ndarray, x0: float) -> tuple[float, np.ndarray, np.ndarray]:
        sol = least_squares(
            lambda x: wts * (data - ref(x[0] * tt)),
            [x0],
            bounds=([0.0], [th_max]),
            jac=lambda x: (-wts * ref.slope(x[0] * tt) * tt)[:, None],
            xtol=1e-14,
            ftol=1e-14,
        )
        return float(sol.x[0]), sol.fun, sol.jac

    x0 = float(np.clip(np.median(theta), 1e-6 * th_max, th_max))
    th_fit, res, jac = fit(kk, x0)
    dof = tt.size - 1
    jtj = float(jac[:, 0] @ jac[:, 0])
    if jtj > 0:
        var = 1.0 / jtj
        if ks is None:
            var *= float(res @ res) / dof if dof > 0 else math.nan
        fit_std = math.sqrt(var) if np.isfinite(var) else math.nan
    else:
        fit_std = math.nan
    model = ref(th_fit * tt)
    interval = None
    if int(n_bootstrap) > 0:
        rng = np.random.default_rng(seed)
        resid = kk - model
        boots = np.array(
            [
                fit(model + rng.choice(resid, resid.size, replace=True), th_fit)[0]
                for _ in range(int(n_bootstrap))
            ]
        )
        interval = (float(np.percentile(boots, 16)), float(np.percentile(boots, 84)))
    return ThetaInference(
        t=tt,
        kappa=kk,
        kappa_std=ks if ks is not None else np.full(tt.size, math.nan),
        theta_t=theta,
        theta_t_std=theta_std,
        in_range=ok,
        theta_mean=mean,
        theta_mean_std=mean_std,
        theta_fit=th_fit,
        theta_fit_std=fit_std,
        theta_fit_interval=interval,
        fit_rms=float(np.sqrt(np.mean((kk - model) ** 2))),
        theta_max=th_max,
        reference=ref,
    )


# --------------------------------------------------------------------------------------------
# From a size-distribution table to Θ, with a bootstrap uncertainty
#: Time units of a size-distribution table's ``time`` column.
TABLE_TIME_UNITS = ("auto", "s", "T0")


def read_size_distribution(path: str | Path, time_unit: str = "auto") -> tuple[pd.DataFrame, str]:
    """Read a size-distribution table (CSV or parquet) with columns ``time``, ``size`` and
    ``count`` (agglomerates of that size in the sample), one row per (time, size).

    ``time_unit``: ``"s"``, ``"T0"`` (the paper's time unit, dnsdem's output) or ``"auto"``:
    T0 when the table sits in a dnsdem run folder (a ``metadata.json`` beside it), else s.
    Returns the table with ``t_s`` [s] added and the unit used.
    """
    from smolagg.io import read_table
    from smolagg.units import PAPER_UNITS

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"size-distribution table not found: {p}")
    choice("time_unit", time_unit, TABLE_TIME_UNITS)
    try:
        frame = read_table(p)
    except ValueError:
        raise
    except Exception as exc:  # parser errors of a damaged file
        raise ValueError(f"{p}: not a readable table ({type(exc).__name__})") from None
    need = {"time", "size", "count"}
    missing = sorted(need - set(frame.columns))
    if missing:
        raise ValueError(
            f"{p}: the table needs columns time, size, count; missing {', '.join(missing)}"
        )
    try:
        t = frame["time"].to_numpy(dtype=float)
        a = frame["size"].to_numpy(dtype=float)
        c = frame["count"].to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{p}: time, size and count must be numbers") from None
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a)) and np.all(np.isfinite(c))):
        raise ValueError(f"{p}: time, size and count must be finite")
    if np.any(t < 0) or np.any(a < 1) or np.any(a != np.round(a)):
        raise ValueError(f"{p}: times must be >= 0 and sizes whole numbers >= 1")
    if np.any(c < 0) or np.any(c != np.round(c)):
        raise ValueError(f"{p}: counts must be whole numbers >= 0")
    unit = time_unit
    if unit == "auto":
        unit = "T0" if (p.parent / "metadata.json").is_file() else "s"
    scale = PAPER_UNITS.time if unit == "T0" else 1.0
    out = pd.DataFrame({"time": t, "t_s": t * scale, "size": a.astype(int), "count": c})
    return out, unit


def _kappa_of_counts(sizes: np.ndarray, counts: np.ndarray, threshold: float) -> float:
    from smolagg.distribution import fit_kappa

    primaries = float(sizes @ counts)
    dense = np.zeros(int(sizes.max()))
    np.add.at(dense, sizes - 1, counts / primaries)
    return fit_kappa(dense, threshold=threshold).kappa


@dataclass(frozen=True)
class TableInference:
    """Θ from a size-distribution table, with its bootstrap uncertainty.

    Attributes
    ----------
    t : snapshot times used [s]; kappa, kappa_std : κ(t) (Eq. 14 fit at the paper's 0.3 %
        cut) and its bootstrap 1σ
    theta : Θ of Eq. (16), the time average of the instantaneous Θ(t) [-]
    theta_std, theta_interval : bootstrap 1σ and (16 %, 84 %) percentiles of Θ
    theta_fit, theta_fit_std : one least-squares Θ for the whole series (weights 1/σ_κ) and
        its bootstrap 1σ
    theta_t : instantaneous Θ(t_k)
    n_bootstrap, uncertainty : resamples and how the uncertainty was obtained
    primaries : primaries in the sample (at the first snapshot)
    time_unit : unit of the table's time column
    inference : the :class:`ThetaInference` of the data
    """

    t: np.ndarray
    kappa: np.ndarray
    kappa_std: np.ndarray
    theta: float
    theta_std: float
    theta_interval: tuple[float, float]
    theta_fit: float
    theta_fit_std: float
    theta_t: np.ndarray
    n_bootstrap: int
    uncertainty: str
    primaries: int
    time_unit: str
    inference: ThetaInference

    def summary(self) -> str:
        """One paragraph for the terminal."""
        lo, hi = self.theta_interval
        return (
            f"Theta = {self.theta:.4g} +/- {self.theta_std:.2g} (Eq. 16 time average; 68 % "
            f"interval {lo:.4g} - {hi:.4g}); least-squares Theta = {self.theta_fit:.4g} +/- "
            f"{self.theta_fit_std:.2g}; {self.t.size} snapshots up to t = {self.t[-1]:.4g} s, "
            f"{self.primaries} primaries; uncertainty: {self.uncertainty}"
        )

    def frame(self) -> pd.DataFrame:
        """κ(t) and Θ(t) as a DataFrame (units in the names)."""
        return pd.DataFrame(
            {
                "t_s": self.t,
                "kappa": self.kappa,
                "kappa_std": self.kappa_std,
                "theta_t": self.theta_t,
            }
        )


def _scene_for_table(path: Path):
    """The design inputs of a dnsdem run folder's ``scene.toml`` (its [scene] St_k and Ad on
    the paper preset), else None."""
    import tomllib

    from smolagg.design import DesignInputs

    f = path.parent / "scene.toml"
    if not f.is_file():
        return None
    try:
        data = tomllib.loads(f.read_text(encoding="utf-8"))
        sc = data["scene"]
        return DesignInputs.paper(St_k=float(sc["St_k"]), Ad=float(sc["Ad"]))
    except (KeyError, TypeError, ValueError, tomllib.TOMLDecodeError):
        return None


def infer_from_table(
    path: str | Path,
    inputs: Any = None,
    *,
    time_unit: str = "auto",
    t_max: float | None = None,
    sizes: int = 50,
    n_bootstrap: int = 200,
    seed: int = 0,
    threshold: float = PAPER_THRESHOLD,
    theta_max: float = 1.0,
    reference: KappaReference | None = None,
    progress: bool = False,
) -> TableInference:
    """Θ (seed Eq. 16) from a size-distribution table: κ(t) by the Eq. (14) fit, inverted
    against κ(t; Θ = 1) of the PBE with the kernel of ``inputs`` (a
    :class:`~smolagg.design.DesignInputs`; default: the scene of the dnsdem run folder, else
    the paper's). A ``reference`` (from :func:`kappa_reference` with the same kernel, reaching
    ``theta_max`` times the last snapshot) saves its solve when several tables share a scene.

    Uncertainty: a bootstrap over the sample. Each resample draws, at every snapshot
    independently, as many agglomerates as the snapshot holds from its observed size
    histogram (multinomial), refits κ(t) and re-infers Θ against the same reference;
    ``theta_std`` is the standard deviation of the resampled Θ, ``kappa_std`` that of κ.
    Snapshots of one run share particles, so this counting-statistics bootstrap is a lower
    bound when snapshots are closely spaced in time.
    """
    from tqdm.auto import tqdm

    from smolagg._checks import integer
    from smolagg.design import DesignInputs

    p = Path(path)
    data, unit = read_size_distribution(p, time_unit)
    if inputs is None:
        inputs = _scene_for_table(p) or DesignInputs()
    if not isinstance(inputs, DesignInputs):
        raise ValueError("inputs must be a smolagg.design.DesignInputs")
    n_size = integer("sizes", sizes, 2, 2000)
    boots = integer("n_bootstrap", n_bootstrap, 10, 100_000)
    thr = positive("threshold", threshold)
    tm = None if t_max is None else positive("t_max", t_max, "s")
    rng = np.random.default_rng(integer("seed", seed, 0))
    snaps = []
    for t_s, group in data.groupby("t_s"):
        if t_s <= 0 or (tm is not None and t_s > tm * (1 + 1e-12)):
            continue
        g = group[group["count"] > 0]
        if g.empty:
            continue
        snaps.append((float(t_s), g["size"].to_numpy(int), g["count"].to_numpy(float)))
    if len(snaps) < 2:
        raise ValueError(f"{p}: need >= 2 snapshots with t > 0 (and t <= t_max) to infer Theta")
    t = np.array([s[0] for s in snaps])
    kappa = np.array([_kappa_of_counts(a, c, thr) for _, a, c in snaps])
    if np.any(~np.isfinite(kappa)):
        raise ValueError(f"{p}: kappa could not be fitted at every snapshot")
    if reference is None:
        kernel = inputs.kernel().matrix(n_size)
        n0 = inputs.scene.number_density
        ref = kappa_reference(kernel, n0, theta_max * t[-1], threshold=thr)
    elif not isinstance(reference, KappaReference):
        raise ValueError("reference must be a KappaReference")
    else:
        ref = reference
    samples = np.empty((boots, t.size))
    bar = tqdm(total=2 * boots, disable=not progress, desc="bootstrap")
    for b in range(boots):
        for k, (_, a, c) in enumerate(snaps):
            draw = rng.multinomial(int(c.sum()), c / c.sum()).astype(float)
            samples[b, k] = _kappa_of_counts(a, draw, thr)
        bar.update(1)
    kstd = np.std(samples, axis=0, ddof=1)
    kstd = np.where(kstd > 0, kstd, 1e-6 * np.maximum(kappa, 1e-3))  # all-equal resamples
    main = infer_theta(t, kappa, kappa_std=kstd, reference=ref, theta_max=theta_max)
    th_mean = np.empty(boots)
    th_fit = np.empty(boots)
    for b in range(boots):
        r = infer_theta(t, samples[b], kappa_std=kstd, reference=ref, theta_max=theta_max)
        th_mean[b], th_fit[b] = r.theta_mean, r.theta_fit
        bar.update(1)
    bar.close()
    first = snaps[0]
    return TableInference(
        t=t,
        kappa=kappa,
        kappa_std=kstd,
        theta=main.theta_mean,
        theta_std=float(np.std(th_mean, ddof=1)),
        theta_interval=(float(np.percentile(th_mean, 16)), float(np.percentile(th_mean, 84))),
        theta_fit=main.theta_fit,
        theta_fit_std=float(np.std(th_fit, ddof=1)),
        theta_t=main.theta_t,
        n_bootstrap=boots,
        uncertainty=f"bootstrap of the agglomerate counts per snapshot ({boots} resamples)",
        primaries=int(first[1] @ first[2]),
        time_unit=unit,
        inference=main,
    )
