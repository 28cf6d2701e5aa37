"""A-priori breakage efficiency: the share of hits on an agglomerate that break one of its bonds.

The population balance's collision-induced breakage term (:mod:`smolagg.pbe.breakage`) needs
β, the probability that a hit breaks a bond. The law here has no fitted parameter. A bond of
two primaries breaks when the impact drives it apart faster than a head-on collision of the
same pair can hold together: when the component of the impact speed along the bond exceeds
the head-on critical velocity v_c of Eq. (18) (:func:`smolagg.collision.critical_velocity`).
For an impact direction isotropic relative to the bond axis, the cosine of the angle between
them is uniform on [0, 1], so a hit at normal speed v breaks the bond with probability

    P_b(v) = max(0, 1 − v_c/v),

and over the impact speeds f(v) of the hits

    β = ∫_{v_c}^∞ (1 − v_c/v) f(v) dv.

For the gamma law of impact speeds (shape k, mean ⟨v⟩; :mod:`smolagg.sticking_headon`) with
z = k v_c/⟨v⟩ and Q the regularised upper incomplete gamma function,

    β = Q(k, z) − z Q(k − 1, z)/(k − 1)   (k > 1).

In the DNS-DEM the breaking probability of a hit against v/v_c follows P_b across Ad = 1.3
and 13 and St_k = 5.8 and 12, and β of the measured speeds comes out 0.559, 0.038, 0.019
against the measured 0.539, 0.043, 0.025 (``docs/validation.md``, "Breakage").
"""

from __future__ import annotations

import numpy as np
from scipy import integrate, special

from smolagg._checks import choice, positive
from smolagg.sticking_headon import IMPACT_GAMMA_SHAPE

__all__ = [
    "DISTRIBUTIONS",
    "breakage_efficiency",
    "breakage_efficiency_for_scene",
    "breakage_probability",
    "scene_breakage_efficiency",
]

#: Impact-speed laws that :func:`breakage_efficiency` integrates over.
DISTRIBUTIONS = ("gamma", "delta")


def breakage_probability(speed: object, critical_velocity: float) -> np.ndarray:
    """P_b = max(0, 1 − v_c/v) [-] for impact speeds v [m/s] ≥ 0 and v_c [m/s] > 0."""
    v = np.asarray(speed, dtype=float)
    if np.any(~np.isfinite(v) | (v < 0)):
        raise ValueError("speed must contain finite values in [0, inf) [m/s]")
    vc = positive("critical_velocity", critical_velocity, "m/s")
    with np.errstate(divide="ignore"):
        return np.where(v > vc, 1.0 - vc / np.where(v > 0, v, 1.0), 0.0)


def breakage_efficiency(
    critical_velocity: float,
    mean_speed: float,
    *,
    distribution: str = "gamma",
    gamma_shape: float = IMPACT_GAMMA_SHAPE,
) -> float:
    """β = E[P_b(v)] [-] over impact speeds of mean ``mean_speed`` [m/s] ("gamma" law of shape
    ``gamma_shape``, or "delta": every hit at the mean), for v_c = ``critical_velocity``
    [m/s]. The default shape is that of :mod:`smolagg.sticking_headon`."""
    vc = positive("critical_velocity", critical_velocity, "m/s")
    vm = positive("mean_speed", mean_speed, "m/s")
    dist = choice("distribution", distribution, DISTRIBUTIONS)
    if dist == "delta":
        return float(breakage_probability(vm, vc))
    k = positive("gamma_shape", gamma_shape)
    z = k * vc / vm
    if k > 1.0:
        return float(
            max(special.gammaincc(k, z) - z * special.gammaincc(k - 1.0, z) / (k - 1.0), 0.0)
        )

    # k ≤ 1: the 1/v moment of the tail by quadrature in x = v/θ
    def integrand(x: float) -> float:
        return (1.0 - z / x) * np.exp((k - 1.0) * np.log(x) - x - special.gammaln(k))

    value, _ = integrate.quad(integrand, z, np.inf, limit=200)
    return float(max(value, 0.0))


def breakage_efficiency_for_scene(scene, mean_normal_velocity: float, gamma_shape: float) -> float:
    """β for a :class:`~smolagg.params.Scene`: v_c of Eq. (18) for its particles, the gamma law
    of impact speeds with mean ``mean_normal_velocity`` [m/s] and shape ``gamma_shape``."""
    from smolagg.collision import critical_velocity

    return breakage_efficiency(
        float(critical_velocity(scene.particles)), mean_normal_velocity, gamma_shape=gamma_shape
    )


def scene_breakage_efficiency(scene, mean_normal_velocity: float | None = None) -> float:
    """β of the law with what smolagg knows of a scene: inside the shipped calibration's range
    its ⟨v_cn⟩ and impact-speed shape (:mod:`smolagg.calibration`), outside the a-priori
    ⟨v_cn⟩ and the default shape; a given ``mean_normal_velocity`` [m/s] replaces the model's."""
    from smolagg.calibration import load_kernel_calibration
    from smolagg.sticking import mean_normal_collision_velocity

    cal = load_kernel_calibration()
    try:
        v_cn, shape = cal.mean_normal_velocity(scene), cal.impact_gamma_shape(scene)
    except ValueError:  # outside the calibration's range
        v_cn, shape = mean_normal_collision_velocity(scene), IMPACT_GAMMA_SHAPE
    if mean_normal_velocity is not None:
        v_cn = mean_normal_velocity
    return breakage_efficiency_for_scene(scene, float(v_cn), shape)
