"""Sticking law Θ(Ad_n) of Eq. (21) and the a-priori ⟨v_cn⟩."""

import math

import numpy as np
import pytest

from smolagg.kernels import ZWWKernel
from smolagg.params import Scene
from smolagg.sticking import (
    adhesion_normal,
    mean_normal_collision_velocity,
    scene_sticking,
    sticking_probability,
)


def test_eq21_branches_and_regimes():
    r = sticking_probability([0.5, 2.0, 12.0, 29.9, 40.0, 50.0, 51.0, 500.0])
    np.testing.assert_allclose(r.theta[:4], 0.017 * np.array([0.5, 2.0, 12.0, 29.9]))
    assert r.theta[5] == 1.0 and r.theta[6] == 1.0 and r.theta[7] == 1.0
    assert list(r.regime) == [
        "extrapolated",
        "linear",
        "linear",
        "linear",
        "bridge",
        "bridge",
        "saturated",
        "saturated",
    ]
    assert list(r.extrapolated) == [True] + [False] * 7


@pytest.mark.parametrize("bridge", ["hermite", "linear"])
def test_bridge_is_continuous_and_monotone(bridge):
    x = np.linspace(0.0, 80.0, 80001)
    t = sticking_probability(x, bridge).theta
    assert np.all(np.diff(t) >= 0)
    assert np.max(np.abs(np.diff(t))) < 2e-5 * 30  # no jump larger than the steepest slope allows
    eps = 1e-9
    lo = sticking_probability([30 - eps, 30 + eps], bridge).theta
    hi = sticking_probability([50 - eps, 50 + eps], bridge).theta
    assert lo[1] - lo[0] < 1e-8 and hi[1] - hi[0] < 1e-8


def test_hermite_bridge_has_continuous_slope():
    h = 1e-6
    for x0, slope in ((30.0, 0.017), (50.0, 0.0)):
        d = sticking_probability([x0 + h, x0 + 2 * h]).theta
        assert (d[1] - d[0]) / h == pytest.approx(slope, abs=1e-4)


def test_bad_input():
    with pytest.raises(ValueError, match="Ad_n"):
        sticking_probability(-1.0)
    with pytest.raises(ValueError, match="bridge"):
        sticking_probability(1.0, bridge="spline")


def test_apriori_mean_normal_velocity_is_flux_weighted_rayleigh_mean():
    sc = Scene.paper()
    w = float(ZWWKernel.for_scene(sc).parts(1, 1)["mean_radial_velocity"])
    sigma = w / math.sqrt(2 / math.pi)
    # flux-weighted mean of a zero-mean Gaussian: int v^2 phi / int v phi = sigma sqrt(pi/2)
    v = np.linspace(0, 12 * sigma, 200001)
    phi = np.exp(-(v**2) / (2 * sigma**2))
    numeric = np.trapezoid(v**2 * phi, v) / np.trapezoid(v * phi, v)
    assert mean_normal_collision_velocity(sc) == pytest.approx(numeric, rel=1e-8)
    assert mean_normal_collision_velocity(sc) == pytest.approx(math.pi / 2 * w, rel=1e-12)


def test_scene_sticking_uses_measured_or_apriori_velocity():
    sc = Scene.paper(Ad=1.3)
    v = 1.0
    assert adhesion_normal(sc, v) == pytest.approx(sc.particles.surface_energy / (80 * v**2 * 1e-5))
    r = scene_sticking(sc, v)
    assert float(r.theta) == pytest.approx(0.017 * adhesion_normal(sc, v))
    assert float(scene_sticking(Scene.paper(Ad=256)).theta) == 1.0
    with pytest.raises(ValueError, match="mean_normal_velocity"):
        adhesion_normal(sc, -1.0)
