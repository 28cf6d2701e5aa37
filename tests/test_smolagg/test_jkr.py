"""Tests of smolagg.jkr: special points, inversion accuracy, the constants of seed Eqs. (17)–(19)
derived from Eq. (17), and numba compilation of the very same functions."""

from __future__ import annotations

import math
from decimal import Decimal, getcontext

import numba
import numpy as np
import pytest
from scipy.integrate import quad

from smolagg import jkr
from smolagg.params import Particles

CBRT6 = 6.0 ** (1.0 / 3.0)


# --------------------------------------------------------------------------------------------
# Special points (docs/dem-models.md, contact mechanics)
def test_zero_force_at_unit_contact_radius():
    assert jkr.normal_elastic_force_ratio(1.0) == 0.0
    assert jkr.normal_elastic_force(1.0, 3.7) == 0.0
    x_eq = jkr.overlap_ratio(1.0)
    assert x_eq == pytest.approx(2.0 / 3.0 * CBRT6, rel=1e-15)
    assert jkr.OVERLAP_RATIO_EQUILIBRIUM == pytest.approx(x_eq, rel=1e-15)
    # the inverse returns â = 1 at the zero-load overlap
    assert jkr.contact_radius_ratio(x_eq) == pytest.approx(1.0, rel=1e-14)


def test_first_touch_contact_radius_and_force():
    a = jkr.contact_radius_ratio(0.0)
    assert a == pytest.approx((2.0 / 3.0) ** (2.0 / 3.0), rel=1e-14)
    assert jkr.A_HAT_TOUCH == pytest.approx(a, rel=1e-14)
    assert jkr.normal_elastic_force_ratio(a) == pytest.approx(-8.0 / 9.0, rel=1e-13)


def test_break_point_at_minus_critical_overlap():
    # δ = −δ_C: end of the stable branch, â = 6^{-2/3}, P = −(5/9)F_C, returned exactly
    a = jkr.contact_radius_ratio(-1.0)
    assert a == pytest.approx(6.0 ** (-2.0 / 3.0), rel=1e-15)
    assert jkr.overlap_ratio(a) == pytest.approx(-1.0, abs=1e-15)
    assert jkr.normal_elastic_force_ratio(a) == pytest.approx(-5.0 / 9.0, rel=1e-13)
    # beyond it there is no contact
    assert math.isnan(jkr.contact_radius_ratio(-1.0 - 1e-15))
    f_c, d_c = 2.0e-6, 3.0e-8
    assert jkr.jkr_normal_force(-d_c * (1.0 + 1e-9), d_c, f_c) == 0.0
    assert jkr.jkr_normal_force(-d_c, d_c, f_c) == pytest.approx(-5.0 / 9.0 * f_c, rel=1e-13)


def test_pull_off_force_is_the_maximum_tension():
    gamma, r = 0.4, 5e-6
    f_c = jkr.pull_off_force(gamma, r)
    assert f_c == pytest.approx(3.0 * math.pi * gamma * r, rel=1e-15)
    a = np.linspace(jkr.A_HAT_BREAK, 2.0, 200_001)
    p = 4.0 * (a**3 - a**1.5)
    k = int(np.argmin(p))
    assert p[k] == pytest.approx(-1.0, abs=1e-9)
    assert a[k] == pytest.approx(jkr.A_HAT_MAX_TENSION, abs=2e-5)
    assert jkr.normal_elastic_force_ratio(jkr.A_HAT_MAX_TENSION) == pytest.approx(-1.0, rel=1e-14)
    assert jkr.OVERLAP_RATIO_MAX_TENSION == pytest.approx(-0.48075, abs=5e-6)
    assert jkr.overlap_ratio(jkr.A_HAT_MAX_TENSION) == pytest.approx(
        jkr.OVERLAP_RATIO_MAX_TENSION, rel=1e-14
    )


def test_special_values_of_the_inverse():
    assert math.isnan(jkr.contact_radius_ratio(math.nan))
    assert jkr.contact_radius_ratio(math.inf) == math.inf
    assert math.isnan(jkr.contact_radius_ratio_warm(-2.0, 1.0))


# --------------------------------------------------------------------------------------------
# Inversion accuracy
def _reference_a_hat(x: float) -> float:
    """â(δ/δ_C) by bisection in 50-digit decimal arithmetic on 2s⁴ − (4/3)s − D, s ≥ 6^{-1/3}."""
    getcontext().prec = 50
    d = Decimal(x) / Decimal(6) ** (Decimal(1) / Decimal(3))
    lo = Decimal(6) ** (Decimal(-1) / Decimal(3))
    hi = Decimal(3) + abs(d) ** (Decimal(1) / Decimal(4))
    for _ in range(200):
        mid = (lo + hi) / 2
        if 2 * mid**4 - Decimal(4) / Decimal(3) * mid - d > 0:
            hi = mid
        else:
            lo = mid
    return float(((lo + hi) / 2) ** 2)


@pytest.mark.parametrize(
    "x",
    [-1.0, -1.0 + 1e-14, -1.0 + 1e-9, -0.999, -0.9, -0.48, 0.0, 0.5, 1.2114, 7.0, 50.0, 1e3, 1e8],
)
def test_inverse_matches_high_precision_reference(x):
    # 1e-12 relative, including the double root at the break point
    ref = _reference_a_hat(x)
    assert jkr.contact_radius_ratio(x) == pytest.approx(ref, rel=1e-12)
    for guess in (0.0, 0.31, 0.9, ref, 3.0 * ref + 5.0, 1e6):
        assert jkr.contact_radius_ratio_warm(x, guess) == pytest.approx(ref, rel=1e-12)


def test_round_trip_over_the_stable_branch():
    # δ → â → δ to 1e-13 (relative to max(1, |δ/δ_C|)) over δ/δ_C ∈ [−1, 50]
    xs = np.concatenate([np.linspace(-1.0, 50.0, 20_001), -1.0 + np.geomspace(1e-15, 1e-2, 200)])
    err = max(
        abs(jkr.overlap_ratio(jkr.contact_radius_ratio(x)) - x) / max(1.0, abs(x)) for x in xs
    )
    assert err < 1e-13
    a = np.array([jkr.contact_radius_ratio(x) for x in np.sort(xs)])
    assert np.all(np.diff(a) >= 0.0)  # monotone on the stable branch
    assert a.min() >= jkr.A_HAT_BREAK


def test_sqrt_form_is_the_square_root():
    for x in (-1.0, -0.7, 0.0, 3.0, 400.0):
        s = jkr.contact_radius_ratio_sqrt_warm(x, 0.9)
        assert s * s == pytest.approx(jkr.contact_radius_ratio(x), rel=1e-14)


# --------------------------------------------------------------------------------------------
# Pair properties and damping
def test_pair_properties():
    assert jkr.reduced_radius(4e-6, 4e-6) == pytest.approx(2e-6, rel=1e-15)
    assert jkr.reduced_mass(3.0, 6.0) == pytest.approx(2.0, rel=1e-15)
    e, nu = 1e8, 0.3
    assert jkr.effective_modulus(e, nu, e, nu) == pytest.approx(e / (2 * (1 - nu**2)), rel=1e-14)


def test_damping_coefficient_is_tsuji_form():
    # η_N = 2α(m a E/3)^{1/2} = α(m k_N)^{1/2} with k_N = (4/3) E a
    alpha, m, a, e = 0.3, 2e-12, 1e-6, 5e7
    k_n = 4.0 / 3.0 * e * a
    assert jkr.normal_damping_coefficient(alpha, m, a, e) == pytest.approx(
        alpha * math.sqrt(m * k_n), rel=1e-14
    )


def test_critical_overlap_and_equilibrium_overlap():
    gamma, r, e = 0.2, 5e-6, 5.5e7
    a0 = jkr.equilibrium_contact_radius(gamma, r, e)
    assert a0**3 == pytest.approx(9 * math.pi * gamma * r**2 / e, rel=1e-14)
    dc = jkr.critical_overlap(gamma, r, e)
    # δ_eq = a0²/(3R) = (2/3)6^{1/3} δ_C
    assert a0**2 / (3 * r) == pytest.approx(jkr.OVERLAP_RATIO_EQUILIBRIUM * dc, rel=1e-14)
    # dimensional JKR: δ = a²/R − 2(πγa/E)^{1/2} ... with the work of adhesion 2γ
    a = 1.3 * a0
    delta = a * a / r - 2.0 * math.sqrt(math.pi * gamma * a / e)
    assert jkr.overlap_ratio(1.3) * dc == pytest.approx(delta, rel=1e-13)
    # and P = 4Ea³/(3R) − 4(πγEa³)^{1/2}
    p = 4 * e * a**3 / (3 * r) - 4 * math.sqrt(math.pi * gamma * e * a**3)
    assert jkr.normal_elastic_force(1.3, jkr.pull_off_force(gamma, r)) == pytest.approx(
        p, rel=1e-13
    )


# --------------------------------------------------------------------------------------------
# Constants of seed Eqs. (18)–(19), derived from Eq. (17)
def _materials(n=25, seed=7):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (
            10 ** rng.uniform(-6.5, -4),  # r_p [m]
            10 ** rng.uniform(1, 4),  # ρ_p [kg/m³]
            10 ** rng.uniform(6, 11),  # E [Pa]
            rng.uniform(0.1, 0.45),  # σ
            10 ** rng.uniform(-2.5, 0.7),  # γ [J/m²]
            10 ** rng.uniform(-2, 1),  # v [m/s]
        )


def test_force_coefficient_3p63_from_eq17():
    # Eq. (17) with δ = δ_C δ̂, t = (δ_C/v) t̂: the force term is (8F_C δ_C/(m v²)) f(â); Eq. (18)
    # writes it c·B², with B from the damping term (2η_N δ_C/(m v) = Bαâ^{1/2}).
    cs = []
    for r, rho, e, nu, g, v in _materials():
        m = 4.0 / 3.0 * math.pi * rho * r**3
        e_ij = jkr.effective_modulus(e, nu, e, nu)
        r_ij = jkr.reduced_radius(r, r)
        m_ij = jkr.reduced_mass(m, m)
        dc = jkr.critical_overlap(g, r_ij, e_ij)
        a0 = jkr.equilibrium_contact_radius(g, r_ij, e_ij)
        # B from the damping term of Eq. (17) at â = 1 and α = 1
        eta = jkr.normal_damping_coefficient(1.0, m_ij, a0, e_ij)
        b = 2.0 * eta * dc / (m * v)
        assert b == pytest.approx(jkr.collision_parameter(v, m_ij, r_ij, e_ij, g), rel=1e-13)
        cs.append(8.0 * jkr.pull_off_force(g, r_ij) * dc / (m * v * v) / b**2)
    cs = np.array(cs)
    assert np.ptp(cs) < 1e-12 * cs.mean()  # a pure number
    assert round(cs.mean(), 2) == 3.63  # the paper's 3.63
    assert cs.mean() == pytest.approx(2.0 * CBRT6, rel=1e-13)
    assert jkr.FORCE_COEFFICIENT == pytest.approx(cs.mean(), rel=1e-13)


def test_b_prefactor_2p24_from_eq17():
    cs = []
    for r, rho, e, nu, g, v in _materials(seed=11):
        m = 4.0 / 3.0 * math.pi * rho * r**3
        e_ij = jkr.effective_modulus(e, nu, e, nu)
        b = jkr.collision_parameter(v, jkr.reduced_mass(m, m), jkr.reduced_radius(r, r), e_ij, g)
        grouping = (e_ij / (rho * v * v)) ** (-1.0 / 3.0) * (g / (rho * v * v * r)) ** (5.0 / 6.0)
        cs.append(b / grouping)
        assert jkr.collision_parameter_identical(v, r, rho, e_ij, g) == pytest.approx(b, rel=1e-12)
    cs = np.array(cs)
    assert np.ptp(cs) < 1e-12 * cs.mean()
    assert round(cs.mean(), 2) == 2.24
    assert jkr.B_PREFACTOR == pytest.approx(cs.mean(), rel=1e-12)


def test_misprinted_mass_would_not_give_the_constants():
    # with m_ij = 1/(m_i + m_j) the "B" of the damping term is not the Eq. (19) grouping
    r, rho, e, nu, g, v = next(_materials(seed=3))
    m = 4.0 / 3.0 * math.pi * rho * r**3
    e_ij = jkr.effective_modulus(e, nu, e, nu)
    r_ij = r / 2
    dc = jkr.critical_overlap(g, r_ij, e_ij)
    a0 = jkr.equilibrium_contact_radius(g, r_ij, e_ij)
    b_bad = 2.0 * jkr.normal_damping_coefficient(1.0, 1.0 / (2 * m), a0, e_ij) * dc / (m * v)
    b_good = jkr.collision_parameter_identical(v, r, rho, e_ij, g)
    assert abs(b_bad / b_good - 1.0) > 0.5


def test_params_particles_agree_with_jkr():
    p = Particles()
    e_ij = jkr.effective_modulus(
        p.youngs_modulus, p.poisson_ratio, p.youngs_modulus, p.poisson_ratio
    )
    r_ij = jkr.reduced_radius(p.radius, p.radius)
    assert p.effective_modulus == pytest.approx(e_ij, rel=1e-14)
    assert p.pull_off_force == pytest.approx(jkr.pull_off_force(p.surface_energy, r_ij), rel=1e-14)
    assert p.equilibrium_contact_radius == pytest.approx(
        jkr.equilibrium_contact_radius(p.surface_energy, r_ij, e_ij), rel=1e-14
    )
    assert p.critical_overlap == pytest.approx(
        jkr.critical_overlap(p.surface_energy, r_ij, e_ij), rel=1e-14
    )
    v = 0.37
    assert p.collision_parameter(v) == pytest.approx(
        jkr.collision_parameter(v, p.reduced_mass, r_ij, e_ij, p.surface_energy), rel=1e-13
    )


# --------------------------------------------------------------------------------------------
# Work of the force law
def test_hysteresis_loss_0p9355_by_quadrature_of_the_force():
    def minus_p(x):
        return -jkr.normal_elastic_force_ratio(jkr.contact_radius_ratio(x))

    w, _ = quad(minus_p, -1.0, 0.0, epsabs=1e-13, epsrel=1e-13, limit=200)
    assert w == pytest.approx(jkr.hysteresis_loss_ratio(jkr.A_HAT_BREAK), rel=1e-10)
    assert round(w, 4) == 0.9355
    w_l, _ = quad(minus_p, jkr.OVERLAP_RATIO_MAX_TENSION, 0.0, epsabs=1e-13, epsrel=1e-13)
    assert w_l == pytest.approx(jkr.hysteresis_loss_ratio(jkr.A_HAT_MAX_TENSION), rel=1e-10)


def test_elastic_energy_is_the_integral_of_the_force():
    assert jkr.elastic_energy_ratio(jkr.A_HAT_TOUCH) == pytest.approx(0.0, abs=1e-15)
    for x in (-0.8, 0.3, 1.2, 6.0):
        h = 1e-5
        up = jkr.elastic_energy_ratio(jkr.contact_radius_ratio(x + h))
        dn = jkr.elastic_energy_ratio(jkr.contact_radius_ratio(x - h))
        p = jkr.normal_elastic_force_ratio(jkr.contact_radius_ratio(x))
        assert (up - dn) / (2 * h) == pytest.approx(p, rel=1e-7, abs=1e-8)


# --------------------------------------------------------------------------------------------
# numba: the same functions compile as written
_SAMPLES = {
    "reduced_radius": (3e-6, 5e-6),
    "reduced_mass": (2e-12, 3e-12),
    "effective_modulus": (1e8, 0.3, 2e9, 0.25),
    "pull_off_force": (0.4, 5e-6),
    "equilibrium_contact_radius": (0.4, 5e-6, 5.5e7),
    "critical_overlap": (0.4, 5e-6, 5.5e7),
    "overlap_ratio": (0.77,),
    "contact_radius_ratio": (0.35,),
    "contact_radius_ratio_warm": (-0.93, 0.5),
    "contact_radius_ratio_sqrt_warm": (12.0, 0.9),
    "normal_elastic_force_ratio": (0.63,),
    "normal_elastic_force": (1.4, 2e-5),
    "jkr_normal_force": (-2e-8, 3e-8, 2e-5),
    "elastic_energy_ratio": (0.5,),
    "hysteresis_loss_ratio": (jkr.A_HAT_BREAK,),
    "normal_damping_coefficient": (0.2, 1e-12, 1e-6, 5e7),
    "collision_parameter": (0.3, 1e-12, 5e-6, 5.5e7, 0.4),
    "collision_parameter_identical": (0.3, 1e-5, 80.0, 5.5e7, 0.4),
    "sphere_mass": (80.0, 1e-5),
    "sphere_moment_of_inertia": (3e-13, 1e-5),
    "hertz_contact_time": (0.2, 1.7e-13, 5e-6, 5.5e7),
}


def test_particle_properties_and_hertz_contact_time():
    m = jkr.sphere_mass(80.0, 1e-5)
    assert m == pytest.approx(4.0 / 3.0 * math.pi * 80.0 * 1e-15, rel=1e-15)
    assert jkr.sphere_moment_of_inertia(m, 1e-5) == pytest.approx(0.4 * m * 1e-10, rel=1e-15)
    # Hertz: t_c = 2.87 (m²/(R E² v))^{1/5}, so t_c ∝ v^{-1/5} and ∝ E^{-2/5}
    t1 = jkr.hertz_contact_time(0.2, m / 2, 5e-6, 5.5e7)
    assert jkr.hertz_contact_time(0.2 * 32, m / 2, 5e-6, 5.5e7) == pytest.approx(t1 / 2, rel=1e-14)
    assert jkr.hertz_contact_time(0.2, m / 2, 5e-6, 5.5e7 * 32) == pytest.approx(t1 / 4, rel=1e-14)
    assert t1 == pytest.approx(2.87 * ((m / 2) ** 2 / (5e-6 * 5.5e7**2 * 0.2)) ** 0.2, rel=1e-14)


def test_array_functions_accept_arrays():
    for name in jkr.ARRAY_FUNCTIONS:
        fn = getattr(jkr, name)
        args = _SAMPLES[name]
        arrays = [np.array([a, 1.5 * a]) for a in args]
        got = fn(*arrays)
        expected = [fn(*[x[k] for x in arrays]) for k in range(2)]
        np.testing.assert_allclose(got, expected, rtol=1e-14, err_msg=name)


def test_every_public_function_has_a_sample():
    funcs = {n for n in jkr.__all__ if callable(getattr(jkr, n))}
    assert funcs == set(_SAMPLES)


@pytest.mark.numba
@pytest.mark.parametrize("name", sorted(_SAMPLES))
def test_numba_compiles_the_same_function(name):
    fn = getattr(jkr, name)
    compiled = numba.njit(fn)
    args = _SAMPLES[name]
    expected = fn(*args)
    got = compiled(*args)
    assert math.isfinite(expected)
    assert got == pytest.approx(expected, rel=1e-14, abs=0.0)
