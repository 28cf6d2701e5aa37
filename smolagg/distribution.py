"""Exponential scaling of early-stage agglomerate sizes, seed Eq. (14), and the κ fit.

    n(A)/n0 = β(κ) exp(−A/κ),   β(κ) = 2 cosh(1/κ) − 2 = 4 sinh²(1/(2κ))             (14)

β follows from conserving the primaries, Σ_A A n(A) = n0: with q = e^{−1/κ},
Σ A β q^A = β q/(1 − q)² = 1 gives β = (1 − q)²/q = q^{-1} − 2 + q = 2cosh(1/κ) − 2.

Exact twin: for a constant kernel K and a monodisperse start the discrete solution is
n(A)/n0 = (τ/2)^{A−1}/(1 + τ/2)^{A+1} with τ = K n0 t, which *is* Eq. (14) with
q = τ/(2 + τ), i.e. κ = 1/ln(1 + 2/τ), and β = 1/((τ/2)(1 + τ/2)) = (1 − q)²/q.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from smolagg._checks import positive

#: The paper's cut: points with n/n0 below 0.3 % are ignored in the fit (seed Sec. III C).
PAPER_THRESHOLD: float = 3e-3


def beta_of_kappa(kappa: float | np.ndarray) -> np.ndarray:
    """β(κ) = 2cosh(1/κ) − 2 = 4 sinh²(1/(2κ)) [-]. Seed Eq. (14), κ > 0 [-]."""
    k = np.asarray(kappa, dtype=float)
    return 4.0 * np.sinh(0.5 / k) ** 2


def exponential_distribution(sizes: object, kappa: float) -> np.ndarray:
    """n(A)/n0 = β(κ) e^{−A/κ} [-] for agglomerate sizes A [-]. Seed Eq. (14)."""
    k = positive("kappa", kappa)
    a = np.asarray(sizes, dtype=float)
    return np.exp(_log_beta(k) - a / k)


def kappa_constant_kernel(tau: float | np.ndarray) -> np.ndarray:
    """κ = 1/ln(1 + 2/τ) [-] of the exact constant-kernel solution, τ = K n0 t [-] (> 0)."""
    t = np.asarray(tau, dtype=float)
    return 1.0 / np.log1p(2.0 / t)


def particle_fraction(n: object, n0: float) -> np.ndarray:
    """P(A) = A n(A)/n0 [-], the fraction of primaries in agglomerates of size A (A = 1..N
    along the last axis); n [1/m³], n0 [1/m³]."""
    x = np.asarray(n, dtype=float)
    sizes = np.arange(1, x.shape[-1] + 1, dtype=float)
    return x * sizes / positive("n0", n0, "1/m^3")


def kappa_from_number(m0_over_n0: object) -> np.ndarray:
    """κ = −1/ln(1 − M0/n0) [-]: the κ of Eq. (14) with the same total number M0 = Σ n(A).

    For Eq. (14), Σ_A n(A)/n0 = β q/(1 − q) = 1 − q with q = e^{−1/κ}. Unlike the paper's
    least-squares fit (whose point set jumps when a size crosses the 0.3 % cut), it is smooth
    in time; where the two differ, the distribution departs from the exponential form.
    M0/n0 = 1 (monodisperse) gives κ = 0; values outside [0, 1] are clipped.
    """
    x = np.clip(np.asarray(m0_over_n0, dtype=float), 0.0, 1.0)
    with np.errstate(divide="ignore"):
        return np.where(x < 1.0, -1.0 / np.log1p(-np.minimum(x, 1.0 - 1e-300)), 0.0)


@dataclass(frozen=True)
class MeanSizes:
    """Mean agglomerate sizes [-] of a discrete distribution (sizes 1..N)."""

    number_mean: float  # M1/M0
    mass_mean: float  # M2/M1, the size a primary finds itself in on average
    fraction_in_agglomerates: float  # 1 − n(1)/M1: primaries in agglomerates of size >= 2


def mean_sizes(n: object) -> MeanSizes:
    """Number- and mass-weighted mean sizes of n(A) [1/m³], A = 1..N."""
    x = np.asarray(n, dtype=float)
    if x.ndim != 1 or not np.any(x > 0):
        raise ValueError("n must be a 1-D distribution with a positive entry")
    s = np.arange(1, x.size + 1, dtype=float)
    m0, m1, m2 = x.sum(), x @ s, x @ s**2
    return MeanSizes(float(m1 / m0), float(m2 / m1), float(1.0 - x[0] / m1))


@dataclass(frozen=True)
class KappaFit:
    """The κ fit of Eq. (14) to one distribution.

    Attributes
    ----------
    kappa, kappa_std : the scale parameter [-] and its 1σ uncertainty (NaN with < 2 points)
    beta : β(κ), or the free prefactor when fitted with ``tie_beta=False``
    rms_log_residual : RMS of ln(n/n0) − ln(model) over the points used [-]
    r_squared : coefficient of determination of ln(n/n0) over the points used [-]
    reduced_chi2 : Σ(residual/σ)²/(m − p) when uncertainties were given, else NaN
    n_points : number of sizes used (n/n0 >= threshold)
    max_size_used : the largest size used
    tie_beta : whether β was tied to κ (the paper's one-parameter form)
    """

    kappa: float
    kappa_std: float
    beta: float
    rms_log_residual: float
    r_squared: float
    reduced_chi2: float
    n_points: int
    max_size_used: int
    tie_beta: bool


def fit_kappa(
    n_over_n0: object,
    sizes: object = None,
    *,
    threshold: float = PAPER_THRESHOLD,
    sigma: object = None,
    tie_beta: bool = True,
) -> KappaFit:
    """Fit Eq. (14) to a scaled distribution n(A)/n0 [-] by least squares in ln(n/n0).

    Parameters
    ----------
    n_over_n0 : n(A)/n0 [-] at ``sizes`` (default 1..len)
    threshold : points with n/n0 < threshold (zeros, the sparse tail) are ignored; the paper
        uses 0.3 %
    sigma : optional 1σ uncertainties of n/n0 [-] (e.g. counting statistics); weights the fit
        by σ/(n/n0), the uncertainty of ln(n/n0), and gives ``reduced_chi2``
    tie_beta : fit κ alone with β = β(κ) (the paper's form, default) or κ and a free β

    Returns
    -------
    KappaFit
        ``kappa_std`` is the Gauss–Newton standard error: from the given σ, or, without them,
        from the residual scatter (so an exact exponential gives 0). With a single usable
        point κ solves β(κ)e^{−A/κ} = n/n0 exactly and ``kappa_std`` is NaN.
    """
    y = np.asarray(n_over_n0, dtype=float).ravel()
    a = np.arange(1, y.size + 1, dtype=float) if sizes is None else np.asarray(sizes, float)
    if a.shape != y.shape:
        raise ValueError(f"sizes must have the shape of n_over_n0 {y.shape}, got {a.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("n_over_n0 must be finite")
    thr = positive("threshold", threshold)
    use = y >= thr
    m = int(use.sum())
    if m == 0:
        raise ValueError(f"no size has n/n0 >= threshold = {thr:g}: nothing to fit")
    ya, aa = y[use], a[use]
    ly = np.log(ya)
    w = np.ones(m)
    if sigma is not None:
        sg = np.broadcast_to(np.asarray(sigma, dtype=float), y.shape)[use]
        if np.any(~(sg > 0)):
            raise ValueError("sigma must be > 0 where n/n0 >= threshold")
        w = ya / sg  # 1/σ of ln y
    p = 1 if tie_beta else 2
    if tie_beta and m == 1:
        return _single_point(float(ya[0]), float(aa[0]), tie_beta)
    if not tie_beta and m < 2:
        raise ValueError("a free-β fit needs >= 2 sizes above the threshold")
    k0 = _initial_kappa(aa, ly)

    if tie_beta:

        def resid(x: np.ndarray) -> np.ndarray:
            k = math.exp(x[0])
            return w * (ly - (_log_beta(k) - aa / k))

        def jac(x: np.ndarray) -> np.ndarray:
            # d ln β/d ln κ = −coth(1/(2κ))/κ, so d resid/d ln κ = −w (A − coth(1/(2κ)))/κ
            k = math.exp(x[0])
            return (-w * (aa - 1.0 / math.tanh(0.5 / k)) / k)[:, None]

        x0 = np.array([math.log(k0)])
    else:

        def resid(x: np.ndarray) -> np.ndarray:
            k = math.exp(x[0])
            return w * (ly - (x[1] - aa / k))

        def jac(x: np.ndarray) -> np.ndarray:
            k = math.exp(x[0])
            return np.column_stack([-w * aa / k, -w])

        x0 = np.array([math.log(k0), _log_beta(k0)])
    x_opt = _gauss_newton_1d(resid, jac, x0) if tie_beta and m > p else None
    if x_opt is None:  # two parameters, or the 1-D iteration did not settle
        sol = least_squares(
            resid, x0, jac=jac, method="lm" if m > p else "trf", xtol=1e-15, ftol=1e-15
        )
        x_opt = sol.x
    kappa = math.exp(x_opt[0])
    res = resid(x_opt)
    jmat = jac(x_opt)
    dof = m - p
    rss = float(res @ res)
    try:
        cov = np.linalg.inv(jmat.T @ jmat)
    except np.linalg.LinAlgError:
        cov = np.full((p, p), np.nan)
    if sigma is None:
        cov = cov * (rss / dof if dof > 0 else math.nan)
    kappa_std = kappa * math.sqrt(cov[0, 0]) if np.isfinite(cov[0, 0]) else math.nan
    model = _log_beta(kappa) - aa / kappa if tie_beta else x_opt[1] - aa / kappa
    r = ly - model
    ss_tot = float(np.sum((ly - ly.mean()) ** 2))
    r2 = 1.0 - float(r @ r) / ss_tot if ss_tot > 0 else math.nan
    chi2 = rss / dof if (sigma is not None and dof > 0) else math.nan
    beta = math.exp(min(_log_beta(kappa), 700.0)) if tie_beta else math.exp(x_opt[1])
    return KappaFit(
        kappa=kappa,
        kappa_std=kappa_std,
        beta=beta,
        rms_log_residual=float(np.sqrt(np.mean(r**2))),
        r_squared=r2,
        reduced_chi2=chi2,
        n_points=m,
        max_size_used=int(aa.max()),
        tie_beta=tie_beta,
    )


@dataclass(frozen=True)
class KappaSeries:
    """κ(t) from fits at each output time. Arrays (nt,); NaN where nothing could be fitted."""

    t: np.ndarray
    kappa: np.ndarray
    kappa_std: np.ndarray
    beta: np.ndarray
    rms_log_residual: np.ndarray
    n_points: np.ndarray


def fit_kappa_series(
    t: object,
    n: object,
    n0: float,
    *,
    threshold: float = PAPER_THRESHOLD,
    tie_beta: bool = True,
) -> KappaSeries:
    """Fit κ at every row of n(t, A) [1/m³] (sizes 1..N), scaled by n0 [1/m³]; rows with no
    point above the threshold give NaN. Works on :class:`smolagg.solvers.PBEResult`
    (``fit_kappa_series(r.t, r.n, r.n_scale)``)."""
    x = np.atleast_2d(np.asarray(n, dtype=float)) / positive("n0", n0, "1/m^3")
    tt = np.asarray(t, dtype=float)
    if tt.shape != (x.shape[0],):
        raise ValueError(f"t must have shape ({x.shape[0]},), got {tt.shape}")
    out = np.full((5, tt.size), np.nan)
    for i, row in enumerate(x):
        if not np.any(row >= threshold):
            continue
        f = fit_kappa(row, threshold=threshold, tie_beta=tie_beta)
        out[:, i] = f.kappa, f.kappa_std, f.beta, f.rms_log_residual, f.n_points
    return KappaSeries(tt, out[0], out[1], out[2], out[3], out[4])


def _gauss_newton_1d(resid, jac, x0: np.ndarray, max_iter: int = 80) -> np.ndarray | None:
    """Minimise |resid(x)|² over one parameter by Gauss–Newton steps with halving (the κ fit
    needs a few; scipy's least_squares costs ~1 ms of set-up per call); None if it does not
    settle to a relative step of 1e-14."""
    x = np.array(x0, dtype=float)
    r = resid(x)
    f = float(r @ r)
    for _ in range(max_iter):
        j = jac(x)[:, 0]
        jj = float(j @ j)
        if not (jj > 0 and math.isfinite(jj)):
            return None
        step = -float(j @ r) / jj
        t = 1.0
        while True:
            xn = x + t * step
            rn = resid(xn)
            fn = float(rn @ rn)
            if fn <= f or t < 1e-10:
                break
            t *= 0.5
        if not math.isfinite(fn):
            return None
        if fn > f:  # no step lowers the sum: x is the minimum to round-off
            return x
        done = abs(t * step) <= 1e-14 * (1.0 + abs(float(x[0])))
        x, r, f = xn, rn, fn
        if done:
            return x
    return None


def _log_beta(kappa: float) -> float:
    """ln β(κ), accurate for small and large κ."""
    if kappa <= 0:
        return math.inf
    x = 0.5 / kappa
    # ln(4 sinh²x) = 2 ln(2 sinh x); for large x, 2 sinh x = e^x (1 − e^{−2x})
    return 2.0 * (x + math.log(-math.expm1(-2.0 * x))) if x > 0 else -math.inf


def _initial_kappa(a: np.ndarray, ly: np.ndarray) -> float:
    """Start value from the log-linear slope (or from a single point)."""
    if a.size >= 2 and np.ptp(a) > 0:
        slope = np.polyfit(a, ly, 1)[0]
        if slope < 0:
            return float(min(max(-1.0 / slope, 1e-3), 1e6))
    return 1.0


def _single_point(y: float, a: float, tie_beta: bool) -> KappaFit:
    """κ from β(κ) e^{−A/κ} = y for one point; for A = 1 exactly (1 − q)² = y, q = e^{−1/κ}
    (κ = 0, the monodisperse limit, for y = 1)."""
    from scipy.optimize import brentq

    if a == 1.0:
        q = 1.0 - math.sqrt(min(y, 1.0))
        kappa = -1.0 / math.log(q) if q > 0 else 0.0
    else:

        def g(lk: float) -> float:
            k = math.exp(lk)
            return _log_beta(k) - a / k - math.log(y)

        lo, hi = math.log(1e-2), math.log(1e8)
        if g(lo) * g(hi) > 0:
            raise ValueError("the single point above the threshold cannot be matched by Eq. (14)")
        kappa = math.exp(brentq(g, lo, hi, xtol=1e-14))
    beta = math.exp(min(_log_beta(kappa), 700.0)) if kappa > 0 else math.inf
    return KappaFit(kappa, math.nan, beta, 0.0, math.nan, math.nan, 1, int(a), tie_beta)
