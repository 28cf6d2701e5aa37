"""Tests of smolagg.sticking_headon: the a-priori head-on sticking probability Θ(Ad_n)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import special

from smolagg import collision, jkr
from smolagg import sticking_headon as sh
from smolagg.params import Scene

S_PAPER = 5.4945e7 / (80.0 * 2.0**2)  # E_ij/(ρ_p⟨v⟩²), paper material at ⟨v_cn⟩ = 2 m/s


def test_rayleigh_is_the_flux_weighted_gaussian():
    # Monte Carlo of the derivation: Gaussian radial velocities, collisions weighted by |w|
    rng = np.random.default_rng(1)
    sigma = 1.7
    w = rng.normal(0.0, sigma, 400_000)
    approaching = w < 0
    v = -w[approaching]
    weight = v / v.sum()
    mean = float(np.sum(weight * v))
    assert mean == pytest.approx(sigma * math.sqrt(math.pi / 2), rel=5e-3)
    # the all-pairs mean |w| is σ(2/π)^{1/2}, so ⟨v_cn⟩ = (π/2)⟨|w|⟩
    assert sh.mean_normal_velocity_from_radial(float(np.mean(np.abs(w)))) == pytest.approx(
        mean, rel=5e-3
    )
    # weighted CDF against the Rayleigh law of mean ⟨v_cn⟩
    for x in (0.5, 1.0, 2.0):
        cdf = float(np.sum(weight[v < x * mean]))
        assert cdf == pytest.approx(1.0 - math.exp(-math.pi / 4 * x * x), abs=5e-3)


@pytest.mark.parametrize("dist", ["rayleigh", "maxwell", "gamma", "gengamma"])
def test_quantiles_have_unit_mean(dist):
    n = 20_000
    u = (np.arange(n) + 0.5) / n
    assert float(np.mean(sh.normal_velocity_quantile(u, dist))) == pytest.approx(1.0, abs=2e-3)


def test_closed_form_against_quadrature():
    alpha = 0.2
    bc = collision.critical_collision_parameter(alpha)
    ad = np.array([0.5, 2.0, 8.0, 20.0, 45.0])
    # closed form in the test: v_c/⟨v⟩ = B_n/B_c, σ = ⟨v⟩(2/π)^{1/2}
    b_n = jkr.B_PREFACTOR * S_PAPER ** (-1 / 3) * ad ** (5 / 6)
    x = b_n / bc
    sigma = math.sqrt(2 / math.pi)
    closed = 1.0 - np.exp(-(x**2) / (2 * sigma**2))
    n = 400
    quad = sh.head_on_sticking_probability(
        ad, stiffness_ratio=S_PAPER, alpha=alpha, method="quadrature", n_nodes=n
    )
    thr = sh.head_on_sticking_probability(ad, stiffness_ratio=S_PAPER, alpha=alpha)
    np.testing.assert_allclose(thr, closed, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(quad, closed, rtol=0, atol=0.5 / n + 1e-12)


def test_gamma_law_closed_form():
    # k = 3/2: P(v < x⟨v⟩) = erf(√(kx)) − 2√(kx/π) e^(−kx), a closed form independent of scipy
    assert sh.IMPACT_GAMMA_SHAPE == 1.5
    ad = np.array([0.3, 2.0, 8.0, 20.0])
    b_n = jkr.B_PREFACTOR * S_PAPER ** (-1 / 3) * ad ** (5 / 6)
    z = 1.5 * b_n / collision.critical_collision_parameter(0.2)
    closed = np.array(
        [math.erf(math.sqrt(q)) - 2 * math.sqrt(q / math.pi) * math.exp(-q) for q in z]
    )
    th = sh.head_on_sticking_probability(
        ad, stiffness_ratio=S_PAPER, alpha=0.2, distribution="gamma"
    )
    np.testing.assert_allclose(th, closed, rtol=1e-10)
    # heavier low-speed tail than the Rayleigh law: more sticking at weak adhesion
    ray = sh.head_on_sticking_probability(ad[:2], stiffness_ratio=S_PAPER, alpha=0.2)
    assert np.all(th[:2] > 1.5 * ray)
    # k = 1: the exponential law, P(v < x⟨v⟩) = 1 − e^(−x)
    th1 = sh.head_on_sticking_probability(
        ad, stiffness_ratio=S_PAPER, alpha=0.2, distribution="gamma", gamma_shape=1.0
    )
    np.testing.assert_allclose(th1, -np.expm1(-z / 1.5), rtol=1e-12)
    q = sh.normal_velocity_quantile(np.array([0.5]), "gamma", gamma_shape=1.0)
    assert q[0] == pytest.approx(math.log(2.0))
    with pytest.raises(ValueError, match="gamma_shape"):
        sh.head_on_sticking_probability(ad, stiffness_ratio=S_PAPER, alpha=0.2, gamma_shape=0)


def test_generalised_gamma_law_closed_forms():
    ad = np.array([0.01, 0.3, 2.0, 8.0, 20.0])
    b_n = jkr.B_PREFACTOR * S_PAPER ** (-1 / 3) * ad ** (5 / 6)
    x = b_n / collision.critical_collision_parameter(0.2)

    def theta(shapes):
        return sh.head_on_sticking_probability(
            ad, stiffness_ratio=S_PAPER, alpha=0.2, distribution="gengamma", gengamma_shapes=shapes
        )

    # c = 1 is the gamma law of shape a
    gam = sh.head_on_sticking_probability(
        ad, stiffness_ratio=S_PAPER, alpha=0.2, distribution="gamma", gamma_shape=1.7
    )
    np.testing.assert_allclose(theta((1.7, 1.0)), gam, rtol=1e-10)
    # a = 1, c = 2 is a Rayleigh law: mean s Γ(3/2) = 1 → P(v < x) = 1 − exp(−π x²/4)
    np.testing.assert_allclose(theta((1.0, 2.0)), -np.expm1(-math.pi / 4 * x**2), rtol=1e-10)
    # a = 1, general c: the Weibull law, s = 1/Γ(1 + 1/c), P = 1 − exp(−(x/s)^c)
    c = 1.6
    s = 1.0 / math.gamma(1.0 + 1.0 / c)
    np.testing.assert_allclose(theta((1.0, c)), -np.expm1(-((x / s) ** c)), rtol=1e-10)
    # the slow tail: P ∝ x^(a c), so the law with the shallower exponent sticks more when weak
    shallow, steep = theta((0.7, 1.67)), theta((1.5, 1.0))
    assert shallow[0] > 2.0 * steep[0]
    # the quantile inverts the CDF
    u = np.array([0.01, 0.3, 0.9])
    q = sh.normal_velocity_quantile(u, "gengamma", gengamma_shapes=(0.7, 1.67))
    s = math.gamma(0.7) / math.gamma(0.7 + 1 / 1.67)
    np.testing.assert_allclose(special.gammainc(0.7, (q / s) ** 1.67), u, rtol=1e-10)
    for bad in ((0.0, 1.0), (1.0, -1.0), (1.0,), "ab"):
        with pytest.raises(ValueError, match="gengamma_shapes"):
            sh.head_on_sticking_probability(
                1.0, stiffness_ratio=S_PAPER, alpha=0.2, gengamma_shapes=bad
            )


def test_maxwell_and_delta_quadrature_agree_with_threshold():
    ad = np.array([1.0, 10.0, 30.0])
    for dist in ("maxwell", "delta", "gamma"):
        kw = {"stiffness_ratio": 1e5, "alpha": 0.3, "distribution": dist}
        a = sh.head_on_sticking_probability(ad, **kw)
        b = sh.head_on_sticking_probability(ad, method="quadrature", n_nodes=400, **kw)
        np.testing.assert_allclose(a, b, atol=0.5 / 400 + 1e-12)
    d = sh.head_on_sticking_probability(ad, stiffness_ratio=1e5, alpha=0.3, distribution="delta")
    assert set(np.unique(d)) <= {0.0, 1.0}


def test_theta_limits_and_monotonicity():
    ad = np.geomspace(1e-4, 1e4, 60)
    for s in (1e3, S_PAPER, 1e8):
        th = sh.head_on_sticking_probability(ad, stiffness_ratio=s, alpha=0.2)
        assert np.all(np.diff(th) >= 0.0)
        assert np.all((th >= 0.0) & (th <= 1.0))
    th = sh.head_on_sticking_probability([0.0, 1e-4, 1e5], stiffness_ratio=S_PAPER, alpha=0.2)
    assert th[0] == 0.0
    assert th[1] < 1e-6
    assert th[2] > 1.0 - 1e-12


def test_theta_depends_on_stiffness_and_damping():
    kw = {"Ad_n": 10.0}
    soft = sh.head_on_sticking_probability(stiffness_ratio=1e4, alpha=0.2, **kw)
    stiff = sh.head_on_sticking_probability(stiffness_ratio=1e7, alpha=0.2, **kw)
    assert soft > stiff  # B ∝ S^{-1/3}
    damped = sh.head_on_sticking_probability(stiffness_ratio=1e7, alpha=0.6, **kw)
    assert damped > stiff
    lammps = sh.head_on_sticking_probability(
        stiffness_ratio=1e7, alpha=0.2, break_rule="force-max", **kw
    )
    assert lammps < stiff  # an earlier break costs less energy to escape: larger B_c


def test_comparison_table_structure():
    df = sh.compare_with_eq21(stiffness_ratio=S_PAPER, alpha=0.2, n_nodes=200)
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == [
        "Ad_n",
        "B_n",
        "vc_over_mean",
        "theta_head_on",
        "theta_head_on_quadrature",
        "theta_eq21_linear_bridge",
        "eq21_segment",
        "ratio",
    ]
    assert len(df) == len(sh.EQ21_COMPARISON_AD_N)
    assert df["Ad_n"].between(1.0, 50.0, inclusive="neither").all()
    assert df["Ad_n"].is_monotonic_increasing
    assert df["theta_head_on"].is_monotonic_increasing
    low = df["Ad_n"] <= 30
    np.testing.assert_allclose(df.loc[low, "theta_eq21_linear_bridge"], 0.017 * df.loc[low, "Ad_n"])
    assert set(df.loc[low, "eq21_segment"]) == {"0.017 Ad_n"}
    assert set(df.loc[~low, "eq21_segment"]) == {"linear bridge 30-50"}
    np.testing.assert_allclose(
        df["theta_head_on_quadrature"], df["theta_head_on"], atol=0.5 / 200 + 1e-12
    )
    np.testing.assert_allclose(df["ratio"], df["theta_head_on"] / df["theta_eq21_linear_bridge"])
    assert df.attrs["B_c"] == pytest.approx(0.3626, abs=1e-4)
    assert {"stiffness_ratio", "alpha", "distribution", "break_rule"} <= set(df.attrs)


def test_table_with_zero_adhesion_has_no_ratio():
    df = sh.compare_with_eq21(stiffness_ratio=1e5, alpha=0.2, Ad_n=[0.0, 10.0], n_nodes=50)
    assert df["theta_head_on"].iloc[0] == 0.0
    assert math.isnan(df["ratio"].iloc[0]) and math.isfinite(df["ratio"].iloc[1])


def test_eq21_linear_bridge():
    th = sh.theta_eq21_linear_bridge([1.0, 30.0, 40.0, 50.0, 80.0])
    np.testing.assert_allclose(th, [0.017, 0.51, 0.755, 1.0, 1.0], rtol=1e-14)


def test_scene_theta_matches_the_dimensional_critical_velocity():
    scene = Scene.paper(Ad=1.3)
    v = 2.0
    th = sh.head_on_theta_for_scene(scene, v)
    # independent route: v_c from the particles, Rayleigh with mean ⟨v_cn⟩
    vc = collision.critical_velocity(scene.particles)
    sigma = v * math.sqrt(2 / math.pi)
    assert th == pytest.approx(1.0 - math.exp(-(vc**2) / (2 * sigma**2)), rel=1e-8)
    # Ad_n given: vary γ at fixed material; the scene's own Ad_n reproduces th
    ad_scene = scene.adhesion_normal(v)
    arr = sh.head_on_theta_for_scene(scene, v, Ad_n=[ad_scene, 2 * ad_scene])
    assert arr[0] == pytest.approx(th, rel=1e-12)
    assert arr[1] > arr[0]
    df = sh.compare_with_eq21_for_scene(scene, v, n_nodes=100)
    assert df.attrs["mean_normal_velocity"] == v
    assert df.attrs["stiffness_ratio"] == pytest.approx(
        scene.particles.effective_modulus / (scene.particles.density * v * v), rel=1e-14
    )


def test_calibrated_theta_uses_the_calibrated_speed_and_impact_law():
    from smolagg.calibration import load_kernel_calibration
    from smolagg.sticking import mean_normal_collision_velocity

    scene = Scene.paper(Ad=1.3)
    cal = load_kernel_calibration()
    v = cal.mean_normal_velocity(scene)
    assert v > mean_normal_collision_velocity(scene)  # the measured speeds exceed the a priori
    a, c = cal.impact_gengamma_shapes(scene)
    assert 0.5 < a < 1.0 and 1.3 < c < 2.0  # St_k = 5.8: a c < k of the gamma law (1.5)
    vc = collision.critical_velocity(scene.particles)
    # generalised gamma law of mean v: P(v_cn < v_c) = P(a, (v_c/s)^c), s = v Γ(a)/Γ(a + 1/c)
    s = v * math.gamma(a) / math.gamma(a + 1.0 / c)
    expected = special.gammainc(a, (vc / s) ** c)
    assert sh.calibrated_head_on_theta(scene) == pytest.approx(expected, rel=1e-6)
    assert sh.calibrated_head_on_theta(scene, 2 * v) < sh.calibrated_head_on_theta(scene)
    with pytest.raises(ValueError):
        sh.calibrated_head_on_theta(Scene.paper(St_k=0.3, Ad=1.3))


@pytest.mark.numba
def test_quadrature_small():
    th = sh.head_on_sticking_probability(
        [5.0], stiffness_ratio=1e4, alpha=0.2, method="quadrature", n_nodes=10
    )
    thr = sh.head_on_sticking_probability([5.0], stiffness_ratio=1e4, alpha=0.2)
    assert abs(th[0] - thr[0]) <= 0.05 + 1e-12


@pytest.mark.parametrize(
    "kwargs",
    [
        {"Ad_n": -1.0},
        {"Ad_n": math.nan},
        {"Ad_n": 1.0, "stiffness_ratio": 0.0},
        {"Ad_n": 1.0, "alpha": -0.1},
        {"Ad_n": 1.0, "distribution": "gauss"},
        {"Ad_n": 1.0, "break_rule": "x"},
        {"Ad_n": 1.0, "method": "mc"},
        {"Ad_n": 1.0, "n_nodes": 3},
        {"Ad_n": 1.0, "n_nodes": 10.5},
    ],
)
def test_bad_input_raises(kwargs):
    args = {"stiffness_ratio": 1e5, "alpha": 0.2, **kwargs}
    ad = args.pop("Ad_n")
    with pytest.raises(ValueError):
        sh.head_on_sticking_probability(ad, **args)


def test_bad_scene_and_table_input_raise():
    with pytest.raises(ValueError):
        sh.head_on_theta_for_scene("scene", 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        sh.head_on_theta_for_scene(Scene.paper(), 0.0)
    with pytest.raises(ValueError):
        sh.compare_with_eq21(stiffness_ratio=1e5, alpha=0.2, Ad_n=[])
    with pytest.raises(ValueError):
        sh.theta_eq21_linear_bridge([-1.0])
    with pytest.raises(ValueError):
        sh.normal_velocity_quantile([0.0, 0.5])
