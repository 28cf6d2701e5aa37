"""Sticking probability Θ(Ad_n) of seed Eq. (21), and Ad_n of Eq. (20) with an a-priori ⟨v_cn⟩.

Eq. (21): Θ = 0.017 Ad_n for 1 < Ad_n < 30 and Θ = 1 for Ad_n > 50. The paper leaves 30–50
open; the bridge is a named option:

``"hermite"`` (default)
    the cubic Hermite polynomial with Θ(30) = 0.51, Θ′(30) = 0.017, Θ(50) = 1, Θ′(50) = 0:
    continuous with a continuous slope at both ends and monotone (both end slopes are below
    three times the secant slope 0.0245, the Fritsch–Carlson condition).
``"linear"``
    the straight line from (30, 0.51) to (50, 1): continuous and monotone, kinked.

Below Ad_n = 1 the paper has no data (Θ < 1e-2 was too small to measure); Θ = 0.017 Ad_n is
then an **extrapolation** and the result flags it.

Ad_n needs the mean normal collision velocity ⟨v_cn⟩. Pass a measured value (dnsdem), or use
:func:`mean_normal_collision_velocity`, an a-priori estimate from the kernel's Gaussian
relative-velocity model: collisions sample the radial relative velocity w at contact with
weight |w| (the flux), so for a zero-mean Gaussian w of variance σ² the normal impact speed is
Rayleigh-distributed, p(v) = (v/σ²) exp(−v²/2σ²), with mean ⟨v_cn⟩ = σ(π/2)^{1/2} =
(π/2)⟨|w_r|⟩. The validation against the DNS-DEM (``docs/validation.md``) finds it 2.35× too
low at St_k = 5.8: the impact speeds of inertial particles are heavy-tailed, not Rayleigh. Eq.
(21) was fitted on measured means, so a measured ⟨v_cn⟩ — or the DNS-DEM calibration's
(:meth:`smolagg.calibration.KernelCalibration.mean_normal_velocity`) — is the better input.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from smolagg._checks import choice, positive
from smolagg.params import Scene

#: Slope of the linear regime of Eq. (21).
LINEAR_SLOPE = 0.017
#: Upper end of the linear regime and the start of saturation in Eq. (21).
LINEAR_UPPER = 30.0
SATURATION_LOWER = 50.0
BRIDGES = ("hermite", "linear")

REGIME_EXTRAPOLATED = "extrapolated"
REGIME_LINEAR = "linear"
REGIME_BRIDGE = "bridge"
REGIME_SATURATED = "saturated"
REGIME_TEXT = {
    REGIME_EXTRAPOLATED: "Ad_n <= 1: Eq. (21) extrapolated below its data (Theta < 1e-2)",
    REGIME_LINEAR: "1 < Ad_n < 30: Eq. (21), Theta = 0.017 Ad_n",
    REGIME_BRIDGE: "30 <= Ad_n <= 50: bridge between the two branches of Eq. (21)",
    REGIME_SATURATED: "Ad_n > 50: Eq. (21), Theta = 1 (hit-and-stick)",
}


@dataclass(frozen=True)
class StickingResult:
    """Θ and its regime for each Ad_n.

    Attributes
    ----------
    adhesion_normal : Ad_n [-]
    theta : Θ [-], in [0, 1]
    regime : one of ``"extrapolated"``, ``"linear"``, ``"bridge"``, ``"saturated"``
    bridge : the bridge option used on 30–50
    """

    adhesion_normal: np.ndarray
    theta: np.ndarray
    regime: np.ndarray
    bridge: str

    @property
    def extrapolated(self) -> np.ndarray:
        """True where Eq. (21) is extrapolated (Ad_n ≤ 1)."""
        return self.regime == REGIME_EXTRAPOLATED


def _hermite_bridge(x: np.ndarray) -> np.ndarray:
    h = SATURATION_LOWER - LINEAR_UPPER
    t = (x - LINEAR_UPPER) / h
    p0, m0, p1, m1 = LINEAR_SLOPE * LINEAR_UPPER, LINEAR_SLOPE, 1.0, 0.0
    t2, t3 = t * t, t * t * t
    return (
        (2 * t3 - 3 * t2 + 1) * p0
        + (t3 - 2 * t2 + t) * h * m0
        + (-2 * t3 + 3 * t2) * p1
        + (t3 - t2) * h * m1
    )


def sticking_probability(adhesion_normal, bridge: str = "hermite") -> StickingResult:
    """Θ(Ad_n) [-] of seed Eq. (21), vectorised, with the regime of each value.

    Parameters
    ----------
    adhesion_normal : array_like, Ad_n ≥ 0 [-] (Eq. 20)
    bridge : ``"hermite"`` (default) or ``"linear"`` on 30 ≤ Ad_n ≤ 50
    """
    choice("bridge", bridge, BRIDGES)
    x = np.asarray(adhesion_normal, dtype=float)
    if not np.all(np.isfinite(x)) or np.any(x < 0):
        raise ValueError("adhesion_normal (Ad_n) must be finite and in [0, inf)")
    lo = LINEAR_SLOPE * LINEAR_UPPER
    if bridge == "hermite":
        mid = _hermite_bridge(np.clip(x, LINEAR_UPPER, SATURATION_LOWER))
    else:
        mid = lo + (1.0 - lo) * (x - LINEAR_UPPER) / (SATURATION_LOWER - LINEAR_UPPER)
    theta = np.where(x < LINEAR_UPPER, LINEAR_SLOPE * x, np.where(x > SATURATION_LOWER, 1.0, mid))
    regime = np.where(
        x <= 1.0,
        REGIME_EXTRAPOLATED,
        np.where(
            x < LINEAR_UPPER,
            REGIME_LINEAR,
            np.where(x <= SATURATION_LOWER, REGIME_BRIDGE, REGIME_SATURATED),
        ),
    )
    return StickingResult(x, np.clip(theta, 0.0, 1.0), regime, bridge)


def relative_velocity_variance(scene: Scene, **zww_options) -> float:
    """σ² = ⟨w_r²⟩_S + ⟨w_r²⟩_A [m²/s²] of monomer pairs at contact (R = 2r_p), from the ZWW
    relative-velocity model (``docs/kernels.md`` W1–W3) with the given
    :class:`~smolagg.kernels.ZWWOptions`."""
    key = tuple(sorted(zww_options.items()))
    try:
        return _memoised_variance(scene, key)
    except TypeError:  # an unhashable option value: no memo
        return _variance(scene, key)


def _variance(scene: Scene, zww_options: tuple) -> float:
    from smolagg.kernels import ZWWKernel

    k = ZWWKernel.for_scene(scene, **dict(zww_options))
    w = float(k.parts(1, 1)["mean_radial_velocity"])
    return (w / math.sqrt(2.0 / math.pi)) ** 2


# memoised per (frozen) scene: a design call asks for it for Θ and again for breakage
_memoised_variance = functools.lru_cache(maxsize=256)(_variance)


def mean_normal_collision_velocity(scene: Scene, **zww_options) -> float:
    """A-priori ⟨v_cn⟩ = σ (π/2)^{1/2} [m/s], the mean of the flux-weighted (Rayleigh) normal
    impact speed implied by the Gaussian radial relative velocity (module docstring)."""
    return math.sqrt(relative_velocity_variance(scene, **zww_options)) * math.sqrt(math.pi / 2.0)


def adhesion_normal(scene: Scene, mean_normal_velocity: float | None = None, **zww_options):
    """Ad_n = γ/(ρ_p⟨v_cn⟩²r_p) [-] (seed Eq. 20) with a measured ⟨v_cn⟩ [m/s], or with the
    a-priori estimate when ``mean_normal_velocity`` is None."""
    if mean_normal_velocity is None:
        v = mean_normal_collision_velocity(scene, **zww_options)
    else:
        v = positive("mean_normal_velocity", mean_normal_velocity, "m/s")
    return scene.adhesion_normal(v)


def scene_sticking(
    scene: Scene,
    mean_normal_velocity: float | None = None,
    bridge: str = "hermite",
    **zww_options,
) -> StickingResult:
    """Θ for a scene: Ad_n from its γ and ⟨v_cn⟩ (measured, or a-priori), then Eq. (21)."""
    return sticking_probability(adhesion_normal(scene, mean_normal_velocity, **zww_options), bridge)
