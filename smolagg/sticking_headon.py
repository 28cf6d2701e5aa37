"""A-priori sticking probability from the head-on JKR collision (beyond the seed paper).

The seed paper fits Θ = 0.017 Ad_n (seed Eq. 21) to DNS-DEM. This module predicts Θ without
a DNS: Θ is the probability that a collision sticks, the head-on outcome of seed Eq. (18)
averaged over the distribution of normal collision velocities v_cn.

Velocity distribution (default ``"rayleigh"``)
----------------------------------------------
Kernel models take the radial relative velocity w of a pair at contact as Gaussian with
variance σ². Pairs that collide are sampled by the flux through the collision sphere, i.e.
with weight |w| on the approaching side (w < 0), so the normal impact speed v = |w| of a
collision has the density

    p(v) ∝ v · exp(−v²/(2σ²))  →  p(v) = (v/σ²) exp(−v²/(2σ²)),   v > 0,

the Rayleigh distribution. Its mean σ(π/2)^{1/2} is set equal to ⟨v_cn⟩ (the mean normal
collision velocity of seed Eq. 20), so σ = ⟨v_cn⟩(2/π)^{1/2}. (The mean of |w| over all pairs
of the same Gaussian is σ(2/π)^{1/2}, so ⟨v_cn⟩ = (π/2)⟨|w_r|⟩: see
:func:`mean_normal_velocity_from_radial`.) Alternatives: ``"maxwell"`` (the speed of an
isotropic 3-D Gaussian relative velocity, mean ⟨v_cn⟩), ``"delta"`` (every collision at
⟨v_cn⟩) and ``"gamma"``: the gamma law of mean ⟨v_cn⟩ and shape k = :data:`IMPACT_GAMMA_SHAPE`,

    p(v) = (k/⟨v_cn⟩)^k v^(k−1) exp(−k v/⟨v_cn⟩) / Γ(k),

the shape measured on dnsdem's impact speeds (``docs/validation.md``). Turbulent impact speeds
are far from Gaussian: at St_k = 5.8 a collision is 3× more likely than by the Rayleigh law
to arrive below ⟨v_cn⟩/4, and those are the collisions that stick at weak adhesion.
``"gengamma"`` is the generalised gamma law of mean ⟨v_cn⟩ and shapes (a, c)
(:data:`IMPACT_GENGAMMA_SHAPES`; c = 1 is the gamma law of shape a),

    p(v) = c v^(ac−1) exp(−(v/s)^c) / (s^(ac) Γ(a)),   s = ⟨v_cn⟩ Γ(a)/Γ(a + 1/c),
    P(v < x) = P(a, (x/s)^c)  (regularised lower incomplete gamma),

whose slow tail P(v < x) ∝ x^(ac) is fitted separately from the fast one: the gamma law's
tail exponent k is too steep at St_k ≥ 5.8 (a c = 1.16 against k = 1.5) and too shallow near
k = 1, so it misses the slowest impacts, which decide Θ at weak adhesion.

Sticking law
------------
B ∝ 1/v (seed Eq. 19): B(v) = B_n ⟨v_cn⟩/v with
B_n = 2.2404 S^{-1/3} Ad_n^{5/6}, S = E_ij/(ρ_p⟨v_cn⟩²) the stiffness ratio and
Ad_n = γ/(ρ_p⟨v_cn⟩² r_p) (seed Eq. 20). A head-on collision sticks iff B > B_c(α), i.e.
iff v < v_c = ⟨v_cn⟩ B_n/B_c(α). So Θ = P(v < v_c), which for the Rayleigh law is

    Θ = 1 − exp(−v_c²/(2σ²)) = 1 − exp(−(π/4)(B_n/B_c)²).

Θ therefore depends on Ad_n **and** on S (and α), not on Ad_n alone. ``method="threshold"``
uses this closed form (the CDF at v_c); ``method="quadrature"`` integrates the integrator's
actual outcome over the distribution (midpoint rule in probability, v_k = F^{-1}((k + ½)/N)),
which needs no threshold property; the two agree to 1/(2N).

Caveats
-------
The model knows only normal, head-on impacts of two primaries. The DNS-DEM behind Eq. (21)
also has oblique impacts (sliding, rolling and twisting dissipation), collisions with and
between agglomerates (several contacts), and a sticking probability inferred from κ(t) rather
than counted per collision. ⟨v_cn⟩ is measured there after lubrication. The stiffness ratio is
not reported in the paper (E is not given), and Θ here moves with S^{-1/3}: compare at the
material actually simulated.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from scipy import special, stats

from smolagg import jkr
from smolagg._checks import choice, non_negative, positive
from smolagg.collision import BREAK_RULES, critical_collision_parameter, head_on

if TYPE_CHECKING:
    from smolagg.params import Scene

__all__ = [
    "DISTRIBUTIONS",
    "EQ21_COMPARISON_AD_N",
    "IMPACT_GAMMA_SHAPE",
    "IMPACT_GENGAMMA_SHAPES",
    "calibrated_head_on_theta",
    "compare_with_eq21",
    "compare_with_eq21_for_scene",
    "head_on_sticking_probability",
    "head_on_theta_for_scene",
    "mean_normal_velocity_from_radial",
    "normal_velocity_quantile",
    "stiffness_ratio",
    "theta_eq21_linear_bridge",
]

#: Normal-velocity distributions of colliding pairs (module docstring).
DISTRIBUTIONS = ("rayleigh", "maxwell", "delta", "gamma", "gengamma")
#: Shape k of the ``"gamma"`` law: the maximum-likelihood fit to the normal impact speeds of the
#: dnsdem 128³ runs at St_k = 5.8 with lubrication (k = 1.49-1.50 at Ad = 1.3, 13 and 64,
#: t > 2 T0; 1.75 without lubrication).
IMPACT_GAMMA_SHAPE = 1.5
#: Shapes (a, c) of the ``"gengamma"`` law: the maximum-likelihood fit at St_k = 5.8 (the
#: paper scene; per St_k in :meth:`smolagg.calibration.KernelCalibration.impact_gengamma_shapes`).
IMPACT_GENGAMMA_SHAPES = (0.696, 1.668)
#: Ad_n values of the default comparison table, inside 1 < Ad_n < 50.
EQ21_COMPARISON_AD_N = (
    1.5,
    2.0,
    3.0,
    5.0,
    7.0,
    10.0,
    15.0,
    20.0,
    25.0,
    30.0,
    35.0,
    40.0,
    45.0,
    49.0,
)
_METHODS = ("threshold", "quadrature")


def stiffness_ratio(effective_modulus: float, density: float, mean_normal_velocity: float) -> float:
    """S = E_ij/(ρ_p⟨v_cn⟩²) [-]; E_ij [Pa], ρ_p [kg/m³], ⟨v_cn⟩ [m/s]. Seed Eq. (19)."""
    e = positive("effective_modulus", effective_modulus, "Pa")
    rho = positive("density", density, "kg/m^3")
    v = positive("mean_normal_velocity", mean_normal_velocity, "m/s")
    return e / (rho * v * v)


def mean_normal_velocity_from_radial(mean_abs_radial_velocity: float) -> float:
    """⟨v_cn⟩ = (π/2)⟨|w_r|⟩ [m/s] for a Gaussian radial relative velocity [m/s].

    ⟨|w_r|⟩ (all pairs at contact, as in the kernel of seed Eq. 15) is σ(2/π)^{1/2}; the
    flux-weighted mean over colliding pairs is σ(π/2)^{1/2}. Lubrication before contact, which
    the DNS-DEM includes, is not in this relation.
    """
    return 0.5 * math.pi * positive("mean_abs_radial_velocity", mean_abs_radial_velocity, "m/s")


def _gengamma_shapes(shapes: tuple[float, float]) -> tuple[float, float]:
    try:
        a, c = (float(x) for x in shapes)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"gengamma_shapes must be a pair (a, c), got {shapes!r}") from exc
    return positive("gengamma_shapes[0] (a)", a), positive("gengamma_shapes[1] (c)", c)


def _gengamma_scale(a: float, c: float) -> float:
    # s of the law of mean 1: mean = s Γ(a + 1/c)/Γ(a)
    return math.exp(math.lgamma(a) - math.lgamma(a + 1.0 / c))


def normal_velocity_quantile(
    u: np.ndarray,
    distribution: str = "rayleigh",
    gamma_shape: float = IMPACT_GAMMA_SHAPE,
    gengamma_shapes: tuple[float, float] = IMPACT_GENGAMMA_SHAPES,
) -> np.ndarray:
    """v/⟨v_cn⟩ at cumulative probability u ∈ (0, 1) for a distribution of mean 1 [-];
    ``gamma_shape`` k > 0 is the shape of the ``"gamma"`` law, ``gengamma_shapes`` (a, c) those
    of the ``"gengamma"`` law (each unused by the other laws)."""
    dist = choice("distribution", distribution, DISTRIBUTIONS)
    k = positive("gamma_shape", gamma_shape)
    a, c = _gengamma_shapes(gengamma_shapes)
    u = np.asarray(u, dtype=float)
    if np.any(~(u > 0.0) | ~(u < 1.0)):
        raise ValueError("u must contain probabilities in (0, 1)")
    if dist == "rayleigh":
        sigma = math.sqrt(2.0 / math.pi)
        return sigma * np.sqrt(-2.0 * np.log1p(-u))
    if dist == "maxwell":
        return stats.maxwell.ppf(u, scale=math.sqrt(math.pi / 8.0))
    if dist == "gamma":
        return stats.gamma.ppf(u, k, scale=1.0 / k)
    if dist == "gengamma":
        return _gengamma_scale(a, c) * special.gammaincinv(a, u) ** (1.0 / c)
    return np.ones_like(u)


def _cdf(x: np.ndarray, dist: str, k: float, shapes: tuple[float, float]) -> np.ndarray:
    # P(v < x ⟨v_cn⟩) for the distribution of mean 1.
    if dist == "rayleigh":
        return -np.expm1(-0.25 * math.pi * x * x)
    if dist == "maxwell":
        return stats.maxwell.cdf(x, scale=math.sqrt(math.pi / 8.0))
    if dist == "gamma":
        return stats.gamma.cdf(x, k, scale=1.0 / k)
    if dist == "gengamma":
        a, c = shapes
        return special.gammainc(a, (np.asarray(x, dtype=float) / _gengamma_scale(a, c)) ** c)
    return (x > 1.0).astype(float)


def head_on_sticking_probability(
    Ad_n: object,
    *,
    stiffness_ratio: float,
    alpha: float,
    distribution: str = "rayleigh",
    break_rule: str = "jkr",
    method: str = "threshold",
    n_nodes: int = 2000,
    gamma_shape: float = IMPACT_GAMMA_SHAPE,
    gengamma_shapes: tuple[float, float] = IMPACT_GENGAMMA_SHAPES,
) -> np.ndarray:
    """A-priori Θ(Ad_n): probability that a collision sticks, head-on outcome averaged over v_cn.

    Parameters
    ----------
    Ad_n : γ/(ρ_p⟨v_cn⟩² r_p) [-] ≥ 0, scalar or array (seed Eq. 20)
    stiffness_ratio : S = E_ij/(ρ_p⟨v_cn⟩²) [-] > 0 (see :func:`stiffness_ratio`)
    alpha : normal damping α [-] ≥ 0
    distribution : "rayleigh" (flux-weighted Gaussian, default), "maxwell", "delta",
        "gamma" or "gengamma" (shapes measured in dnsdem)
    break_rule : "jkr" or "force-max" (:mod:`smolagg.collision`)
    method : "threshold" (Θ = CDF(v_c), exact given B_c) or "quadrature" (integrate the
        integrated outcome over the distribution with ``n_nodes`` points; error ≤ 1/(2N))
    n_nodes : N for the quadrature, in [10, 10⁶]
    gamma_shape : shape k > 0 of the ``"gamma"`` law (default :data:`IMPACT_GAMMA_SHAPE`, the
        St_k = 5.8 value; :meth:`smolagg.calibration.KernelCalibration.impact_gamma_shape`
        gives it per St_k)
    gengamma_shapes : shapes (a, c), both > 0, of the ``"gengamma"`` law (default
        :data:`IMPACT_GENGAMMA_SHAPES`, the St_k = 5.8 values)

    Returns
    -------
    Θ [-] with the shape of ``Ad_n``.
    """
    ad = np.asarray(Ad_n, dtype=float)
    if np.any(~np.isfinite(ad) | (ad < 0.0)):
        raise ValueError("Ad_n must contain finite values in [0, inf)")
    s = positive("stiffness_ratio", stiffness_ratio)
    al = non_negative("alpha", alpha)
    dist = choice("distribution", distribution, DISTRIBUTIONS)
    rule = choice("break_rule", break_rule, BREAK_RULES)
    meth = choice("method", method, _METHODS)
    k = positive("gamma_shape", gamma_shape)
    shapes = _gengamma_shapes(gengamma_shapes)
    if int(n_nodes) != n_nodes or not (10 <= n_nodes <= 1_000_000):
        raise ValueError(f"n_nodes must be an integer in [10, 1000000], got {n_nodes!r}")
    b_n = jkr.B_PREFACTOR * s ** (-1.0 / 3.0) * ad ** (5.0 / 6.0)
    if meth == "threshold":
        bc = critical_collision_parameter(al, break_rule=rule)
        return _cdf(b_n / bc, dist, k, shapes)
    # quadrature over the actual head-on outcome
    if dist == "delta":
        v = np.ones(1)
        weights = np.ones(1)
    else:
        u = (np.arange(int(n_nodes)) + 0.5) / int(n_nodes)
        v = normal_velocity_quantile(u, dist, k, shapes)
        weights = np.full(u.size, 1.0 / u.size)
    flat = b_n.ravel()
    theta = np.zeros(flat.size)
    live = flat > 0.0
    if np.any(live):
        res = head_on(flat[live, None] / v[None, :], al, break_rule=rule, rtol=1e-10)
        theta[live] = res.stuck @ weights
    return theta.reshape(b_n.shape)


def theta_eq21_linear_bridge(Ad_n: object) -> np.ndarray:
    """Seed Eq. (21) with a linear bridge, for comparison only [-].

    Θ = 0.017 Ad_n for Ad_n ≤ 30; linear from 0.51 at Ad_n = 30 to 1 at Ad_n = 50 (the paper
    gives no law there: this bridge is ours); 1 for Ad_n ≥ 50. Below Ad_n = 1 (outside the
    paper's fit) the linear law is extrapolated. The project's official Θ(Ad_n) law is
    ``smolagg.sticking``.
    """
    ad = np.asarray(Ad_n, dtype=float)
    if np.any(~np.isfinite(ad) | (ad < 0.0)):
        raise ValueError("Ad_n must contain finite values in [0, inf)")
    bridge = 0.51 + (1.0 - 0.51) * (ad - 30.0) / 20.0
    return np.where(ad <= 30.0, 0.017 * ad, np.where(ad < 50.0, bridge, 1.0))


def _segment(ad: float) -> str:
    if ad <= 30.0:
        return "0.017 Ad_n"
    if ad < 50.0:
        return "linear bridge 30-50"
    return "1"


def compare_with_eq21(
    *,
    stiffness_ratio: float,
    alpha: float,
    Ad_n: object = EQ21_COMPARISON_AD_N,
    distribution: str = "rayleigh",
    break_rule: str = "jkr",
    n_nodes: int = 2000,
) -> pd.DataFrame:
    """Table of the a-priori head-on Θ against seed Eq. (21) over 1 < Ad_n < 50.

    Columns: ``Ad_n``; ``B_n`` (B at ⟨v_cn⟩, seed Eq. 19); ``vc_over_mean`` (v_c/⟨v_cn⟩);
    ``theta_head_on`` (threshold method); ``theta_head_on_quadrature`` (integrated outcome,
    ``n_nodes`` points); ``theta_eq21_linear_bridge`` (:func:`theta_eq21_linear_bridge`);
    ``eq21_segment`` (which piece of that law applies); ``ratio`` (head-on / Eq. 21).
    ``DataFrame.attrs`` records S, α, the distribution, the break rule and B_c.
    """
    ad = np.atleast_1d(np.asarray(Ad_n, dtype=float))
    if ad.ndim != 1 or ad.size == 0:
        raise ValueError("Ad_n must be a non-empty 1-d sequence")
    kw = {
        "stiffness_ratio": stiffness_ratio,
        "alpha": alpha,
        "distribution": distribution,
        "break_rule": break_rule,
    }
    th = head_on_sticking_probability(ad, **kw)
    thq = head_on_sticking_probability(ad, method="quadrature", n_nodes=n_nodes, **kw)
    bc = critical_collision_parameter(float(alpha), break_rule=break_rule)
    b_n = jkr.B_PREFACTOR * float(stiffness_ratio) ** (-1.0 / 3.0) * ad ** (5.0 / 6.0)
    eq21 = theta_eq21_linear_bridge(ad)
    df = pd.DataFrame(
        {
            "Ad_n": ad,
            "B_n": b_n,
            "vc_over_mean": b_n / bc,
            "theta_head_on": th,
            "theta_head_on_quadrature": thq,
            "theta_eq21_linear_bridge": eq21,
            "eq21_segment": [_segment(a) for a in ad],
            "ratio": np.divide(th, eq21, out=np.full_like(th, np.nan), where=eq21 > 0),
        }
    )
    df.attrs.update(
        {
            "stiffness_ratio": float(stiffness_ratio),
            "alpha": float(alpha),
            "distribution": distribution,
            "break_rule": break_rule,
            "B_c": bc,
            "n_nodes": int(n_nodes),
        }
    )
    return df


def _scene_material(scene: Scene, mean_normal_velocity: float) -> tuple[float, float]:
    from smolagg.params import Scene

    if not isinstance(scene, Scene):
        raise ValueError("scene must be a smolagg.params.Scene")
    p = scene.particles
    s = stiffness_ratio(p.effective_modulus, p.density, mean_normal_velocity)
    return s, p.damping


def head_on_theta_for_scene(
    scene: Scene,
    mean_normal_velocity: float,
    Ad_n: object = None,
    *,
    distribution: str = "rayleigh",
    break_rule: str = "jkr",
    method: str = "threshold",
    gamma_shape: float = IMPACT_GAMMA_SHAPE,
    gengamma_shapes: tuple[float, float] = IMPACT_GENGAMMA_SHAPES,
) -> np.ndarray | float:
    """Θ for a :class:`~smolagg.params.Scene` at a mean normal collision velocity ⟨v_cn⟩ [m/s].

    S = E_ij/(ρ_p⟨v_cn⟩²) and α come from ``scene.particles``. ``Ad_n=None`` uses the scene's γ
    (Ad_n = ``scene.adhesion_normal(⟨v_cn⟩)``) and returns a float; otherwise Θ is evaluated at
    the given Ad_n values, i.e. varying γ at a fixed material, and returns an array.
    """
    s, alpha = _scene_material(scene, mean_normal_velocity)
    scalar = Ad_n is None
    ad = scene.adhesion_normal(mean_normal_velocity) if scalar else Ad_n
    th = head_on_sticking_probability(
        ad,
        stiffness_ratio=s,
        alpha=alpha,
        distribution=distribution,
        break_rule=break_rule,
        method=method,
        gamma_shape=gamma_shape,
        gengamma_shapes=gengamma_shapes,
    )
    return float(th) if scalar else th


def calibrated_head_on_theta(scene: Scene, mean_normal_velocity: float | None = None) -> float:
    """Θ of the calibrated model: P(v_cn < v_c) with the head-on v_c of Eq. (18) under the
    generalised gamma law of impact speeds (the gamma law for a calibration without its
    shapes), at the shipped calibration's ⟨v_cn⟩ and shapes for the scene
    (:mod:`smolagg.calibration`); a given ``mean_normal_velocity`` [m/s] replaces the
    calibrated one. Raises ValueError outside the calibration's range."""
    from smolagg.calibration import load_kernel_calibration

    cal = load_kernel_calibration()
    v = cal.mean_normal_velocity(scene) if mean_normal_velocity is None else mean_normal_velocity
    shapes = cal.impact_gengamma_shapes(scene)
    if shapes is None:
        shape = cal.impact_gamma_shape(scene)
        return float(head_on_theta_for_scene(scene, v, distribution="gamma", gamma_shape=shape))
    return float(head_on_theta_for_scene(scene, v, distribution="gengamma", gengamma_shapes=shapes))


def compare_with_eq21_for_scene(
    scene: Scene,
    mean_normal_velocity: float,
    *,
    Ad_n: object = EQ21_COMPARISON_AD_N,
    distribution: str = "rayleigh",
    break_rule: str = "jkr",
    n_nodes: int = 2000,
) -> pd.DataFrame:
    """:func:`compare_with_eq21` at a scene's material (E_ij, ρ_p, α) and ⟨v_cn⟩ [m/s]."""
    s, alpha = _scene_material(scene, mean_normal_velocity)
    df = compare_with_eq21(
        stiffness_ratio=s,
        alpha=alpha,
        Ad_n=Ad_n,
        distribution=distribution,
        break_rule=break_rule,
        n_nodes=n_nodes,
    )
    df.attrs["mean_normal_velocity"] = float(mean_normal_velocity)
    return df
