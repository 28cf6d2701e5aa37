"""Tests of smolagg.collision: analytic twins of the head-on JKR collision (seed Eqs. 17–19),
the Hertz-damping limit, the B_crit table of docs/dem-models.md, a scipy reference, the
dimensional Eq. (17), stability over B ∈ [1e-3, 1e3], α ∈ [0, 2], and input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from smolagg import collision, jkr
from smolagg.params import Particles

K = jkr.FORCE_COEFFICIENT  # 2·6^{1/3}, derived from Eq. (17) in test_jkr


def _work_to_break(d_break: float) -> float:
    """W/(F_C δ_C) = ∫_{δ_b}^{0} (−P/F_C) dδ̂ on the stable branch, from the force law."""

    def minus_p(x):
        return -jkr.normal_elastic_force_ratio(jkr.contact_radius_ratio(x))

    w, _ = quad(minus_p, d_break, 0.0, epsabs=1e-14, epsrel=1e-13, limit=200)
    return w


def _b_crit_undamped(d_break: float) -> float:
    # Energy balance of Eq. (18) with α = 0: ½ = (K B²/4) W  ⇒  B_c = (2/(K W))^{1/2}
    return math.sqrt(2.0 / (K * _work_to_break(d_break)))


# --------------------------------------------------------------------------------------------
# α = 0: the only loss is the JKR hysteresis
@pytest.mark.parametrize(
    "rule, d_break", [("jkr", -1.0), ("force-max", jkr.OVERLAP_RATIO_MAX_TENSION)]
)
def test_undamped_restitution_closed_form(rule, d_break):
    bc = _b_crit_undamped(d_break)
    assert bc == pytest.approx(collision.critical_collision_parameter_undamped(rule), rel=1e-10)
    b = np.array([1e-3, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99, 0.999]) * bc
    res = collision.head_on(b, 0.0, break_rule=rule)
    e_exact = np.sqrt(1.0 - (b / bc) ** 2)
    assert not res.stuck.any()
    np.testing.assert_allclose(res.restitution, e_exact, rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.viscous_loss, 0.0, atol=1e-15)
    np.testing.assert_allclose(res.adhesive_loss, (b / bc) ** 2, rtol=1e-9)
    assert res.energy_error.max() < 1e-7
    above = collision.head_on(bc * np.array([1.0001, 1.1, 3.0]), 0.0, break_rule=rule)
    assert above.stuck.all()


def test_undamped_values_match_the_spec():
    assert _b_crit_undamped(-1.0) == pytest.approx(0.7670, abs=5e-5)
    assert _b_crit_undamped(jkr.OVERLAP_RATIO_MAX_TENSION) == pytest.approx(1.0914, abs=5e-5)


@pytest.mark.numba
def test_undamped_closed_form_small():
    # quick twin, also run with NUMBA_DISABLE_JIT=1 (pure Python kernel)
    bc = _b_crit_undamped(-1.0)
    b = np.array([0.2, 0.6])
    res = collision.head_on(b, 0.0, rtol=1e-9)
    np.testing.assert_allclose(res.restitution, np.sqrt(1 - (b / bc) ** 2), atol=1e-6)
    assert collision.head_on(0.8, 0.0).stuck


def test_critical_b_root_finding_undamped():
    for rule, d_break in (("jkr", -1.0), ("force-max", jkr.OVERLAP_RATIO_MAX_TENSION)):
        bc = collision.critical_collision_parameter(0.0, break_rule=rule)
        assert bc == pytest.approx(_b_crit_undamped(d_break), rel=1e-8)


# --------------------------------------------------------------------------------------------
# Damped collisions
def _hertz_restitution(alpha: float) -> float:
    """e of the undamped-adhesion (Hertz) limit, from Eq. (18) at large â.

    For â ≫ 1, δ̂ = K â² and f = â³; with δ̂ = λx, t̂ = λs, λ = K^{1/5}B^{-4/5} the equation
    becomes x″ + α x^{1/4} x′ + x^{3/2} = 0 with x(0) = 0, x′(0) = 1 (no B left).
    """

    def rhs(_t, y):
        x = max(y[0], 0.0)
        return [y[1], -alpha * x**0.25 * y[1] - x**1.5]

    def back(_t, y):
        return y[0]

    back.terminal = True
    back.direction = -1
    sol = solve_ivp(
        rhs,
        (0, 100),
        [0, 1],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        events=back,
        first_step=1e-6,
    )
    return abs(sol.y_events[0][0][1])


HERTZ_TABLE = {0.05: 0.932, 0.1: 0.869, 0.2: 0.754, 0.3: 0.654, 0.5: 0.486, 0.7: 0.355, 1.0: 0.208}


@pytest.mark.parametrize("alpha", sorted(HERTZ_TABLE))
def test_restitution_tends_to_hertz_damping_limit(alpha):
    e_h = _hertz_restitution(alpha)
    # the table of docs/dem-models.md (normal damping)
    assert e_h == pytest.approx(HERTZ_TABLE[alpha], abs=6e-4)
    # adhesive correction ∝ â^{-3/2} ∝ B^{3/5}: Richardson-extrapolate B → 0
    e1, e2 = collision.head_on([1e-4, 1e-5], alpha).restitution
    assert abs(e2 - e_h) < 3e-3
    assert abs(e2 - e_h) < abs(e1 - e_h)
    assert e2 + (e2 - e1) / (10**0.6 - 1.0) == pytest.approx(e_h, abs=3e-5)


def test_alpha_0p2_values_of_the_spec():
    b = np.array([0.02, 0.05, 0.1, 0.2, 0.3])
    res = collision.head_on(b, 0.2)
    np.testing.assert_allclose(res.restitution, [0.729, 0.704, 0.659, 0.541, 0.347], atol=6e-4)
    assert collision.head_on(0.4, 0.2).stuck


@pytest.mark.parametrize("b", [0.01, 0.05, 0.2, 0.45])
def test_restitution_decreases_with_alpha(b):
    alpha = np.linspace(0.0, 0.6, 25)
    res = collision.head_on(b, alpha)
    e = res.restitution
    moving = ~res.stuck
    assert moving[0]
    assert np.all(np.diff(e[moving]) < 0.0)
    # once captured, stays captured at larger damping
    if res.stuck.any():
        assert np.all(res.stuck[np.argmax(res.stuck) :])


def test_energy_balance_of_damped_rebounds():
    res = collision.head_on(np.array([0.01, 0.1, 0.3]), 0.25)
    assert not res.stuck.any()
    total = res.restitution**2 + res.viscous_loss + res.adhesive_loss
    np.testing.assert_allclose(total, 1.0, atol=1e-8)
    assert np.all(res.viscous_loss > 0)
    bc0 = collision.critical_collision_parameter_undamped()
    np.testing.assert_allclose(res.adhesive_loss, (res.collision_parameter / bc0) ** 2, rtol=1e-12)


B_CRIT_TABLE = {
    "jkr": {0.0: 0.7670, 0.1: 0.5020, 0.2: 0.3626, 0.3: 0.2739, 0.5: 0.1657, 1.0: 0.0485},
    "force-max": {0.0: 1.0914, 0.1: 0.6368, 0.2: 0.4435, 0.3: 0.3297, 0.5: 0.1972, 1.0: 0.0576},
}


@pytest.mark.parametrize("rule", sorted(B_CRIT_TABLE))
def test_b_crit_table(rule):
    alphas = np.array(sorted(B_CRIT_TABLE[rule]))
    bc = collision.critical_collision_parameter(alphas, break_rule=rule)
    expected = np.array([B_CRIT_TABLE[rule][a] for a in alphas])
    np.testing.assert_allclose(bc, expected, rtol=1.1e-3)
    assert np.all(np.diff(bc) < 0)


def test_b_crit_is_the_outcome_threshold():
    for alpha in (0.05, 0.3, 1.5):
        bc = collision.critical_collision_parameter(alpha)
        res = collision.head_on(bc * np.array([1 - 1e-6, 1 + 1e-6]), alpha, rtol=1e-11)
        assert not res.stuck[0] and res.stuck[1]
        assert res.restitution[0] < 5e-3


# --------------------------------------------------------------------------------------------
# Compiled kernel against the plain scipy reference
CASES = [
    (0.003, 0.0, "jkr"),
    (0.05, 0.2, "jkr"),
    (0.3, 0.1, "jkr"),
    (0.45, 0.0, "force-max"),
    (0.2, 0.7, "force-max"),
    (0.6, 0.3, "jkr"),
    (5.0, 1.0, "jkr"),
]


@pytest.mark.parametrize("b, alpha, rule", CASES)
def test_kernel_matches_scipy_reference(b, alpha, rule):
    ref = collision.head_on_reference(b, alpha, break_rule=rule)
    res = collision.head_on(b, alpha, break_rule=rule)
    assert bool(res.stuck) == ref["stuck"]
    assert float(res.max_overlap) == pytest.approx(ref["max_overlap"], rel=1e-8)
    if not ref["stuck"]:
        assert float(res.restitution) == pytest.approx(ref["restitution"], abs=1e-8)
        assert float(res.contact_duration) == pytest.approx(ref["contact_duration"], rel=1e-8)
        assert float(res.viscous_loss) == pytest.approx(ref["viscous_loss"], abs=1e-8)
        assert float(res.adhesive_loss) == pytest.approx(ref["adhesive_loss"], rel=1e-12)
    else:
        assert res.contact_duration == math.inf
        # stop points differ (step end vs located event): losses agree loosely
        assert float(res.viscous_loss) == pytest.approx(ref["viscous_loss"], abs=1e-2)


@pytest.mark.numba
def test_kernel_matches_reference_small():
    ref = collision.head_on_reference(0.1, 0.3)
    res = collision.head_on(0.1, 0.3, rtol=1e-9)
    assert float(res.restitution) == pytest.approx(ref["restitution"], abs=1e-7)
    assert float(res.max_overlap) == pytest.approx(ref["max_overlap"], rel=1e-7)


# --------------------------------------------------------------------------------------------
# Dimensional twin: seed Eq. (17) in SI
def test_dimensional_eq17_twin():
    p = Particles(surface_energy=0.05, damping=0.2)
    v = 6.0
    m = p.mass
    e_ij, r_ij = p.effective_modulus, p.reduced_radius
    f_c = jkr.pull_off_force(p.surface_energy, r_ij)
    dc = jkr.critical_overlap(p.surface_energy, r_ij, e_ij)
    a0 = jkr.equilibrium_contact_radius(p.surface_energy, r_ij, e_ij)
    m_ij = jkr.reduced_mass(m, m)

    def rhs(_t, y):
        a_hat = jkr.contact_radius_ratio(max(y[0] / dc, -1.0))
        eta = jkr.normal_damping_coefficient(p.damping, m_ij, a_hat * a0, e_ij)
        force = jkr.normal_elastic_force(a_hat, f_c)
        return [y[1], -(2.0 * eta * y[1] + 2.0 * force) / m]  # Eq. (17): 8F_C f = 2P

    def brk(_t, y):
        return y[0] + dc

    brk.terminal = True
    brk.direction = -1

    def peak(_t, y):
        return y[1]

    peak.direction = -1
    t_scale = dc / v
    sol = solve_ivp(
        rhs,
        (0, 200 * t_scale),
        [0.0, v],
        method="DOP853",
        rtol=1e-11,
        atol=[1e-14 * dc, 1e-14 * v],
        events=[brk, peak],
        first_step=1e-4 * t_scale,
    )
    assert sol.t_events[0].size == 1
    e_si = abs(sol.y_events[0][0][1]) / v
    res = collision.head_on_impacts(
        v, p.radius, p.density, p.youngs_modulus, p.poisson_ratio, p.surface_energy, p.damping
    )
    assert float(res.collision_parameter) == pytest.approx(p.collision_parameter(v), rel=1e-12)
    assert not res.stuck
    assert float(res.restitution) == pytest.approx(e_si, abs=1e-7)
    assert float(res.contact_duration_si) == pytest.approx(sol.t_events[0][0], rel=1e-7)
    assert float(res.max_overlap_si) == pytest.approx(sol.y_events[1][0][0], rel=1e-8)
    assert float(res.overlap_scale) == pytest.approx(dc, rel=1e-12)


def test_critical_velocity():
    p = Particles(damping=0.0)
    vc = collision.critical_velocity(p)
    # α = 0: v_c = 1.035 (F_C⁵/(m_ij³ R_ij E_ij²))^{1/6} for α = 0
    f_c, m_ij, r_ij, e_ij = p.pull_off_force, p.reduced_mass, p.reduced_radius, p.effective_modulus
    assert vc == pytest.approx(1.035 * (f_c**5 / (m_ij**3 * r_ij * e_ij**2)) ** (1 / 6), rel=1e-3)
    p2 = Particles(damping=0.3)
    vc2 = collision.critical_velocity(p2)
    args = (p2.radius, p2.density, p2.youngs_modulus, p2.poisson_ratio, p2.surface_energy, 0.3)
    res = collision.head_on_impacts(vc2 * np.array([1 - 1e-6, 1 + 1e-6]), *args, rtol=1e-11)
    assert res.stuck[0] and not res.stuck[1]
    assert collision.critical_velocity(p2, damping=0.0) < vc2  # damping helps capture
    many = collision.critical_velocity_from_properties(*args[:-1], np.array([0.0, 0.3]))
    np.testing.assert_allclose(many, [collision.critical_velocity(p2, damping=0.0), vc2], rtol=1e-8)


# --------------------------------------------------------------------------------------------
# Stability, bounded work and input checks
def test_stable_over_the_whole_range():
    b = np.geomspace(1e-3, 1e3, 31)
    alpha = np.linspace(0.0, 2.0, 11)
    bb, aa = np.meshgrid(b, alpha, indexing="ij")
    for rule in collision.BREAK_RULES:
        res = collision.head_on(bb, aa, break_rule=rule)
        assert res.ok
        for name in ("restitution", "max_overlap", "viscous_loss", "adhesive_loss"):
            assert np.all(np.isfinite(getattr(res, name))), name
        assert np.all(np.isfinite(res.decision_time))
        assert res.n_steps.max() < 2000  # bounded work, independent of B
        assert np.all((res.restitution >= 0) & (res.restitution < 1))
        assert res.energy_error.max() < 1e-6
        # capture is monotone in B at every α: stuck iff B > B_c
        s = res.stuck
        assert np.all(np.diff(s.astype(int), axis=0) >= 0)
        assert s[-1].all() and not s[0, alpha < 1.5].any()  # B_c(2) = 1.6e-4 < 1e-3


def test_result_shapes_and_scales():
    res = collision.head_on(np.array([[0.1], [0.9]]), np.array([0.0, 0.2, 0.4]))
    assert res.stuck.shape == (2, 3)
    assert np.all(np.isnan(res.time_scale))
    assert np.all(res.contact_duration[res.stuck] == math.inf)
    assert np.all(res.restitution[res.stuck] == 0.0)
    assert res.wall_time >= 0.0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"collision_parameter": 0.0},
        {"collision_parameter": -1.0},
        {"collision_parameter": math.nan},
        {"collision_parameter": math.inf},
        {"collision_parameter": "x"},
        {"collision_parameter": 0.3, "damping": -0.1},
        {"collision_parameter": 0.3, "damping": math.nan},
        {"collision_parameter": 0.3, "break_rule": "lammps"},
        {"collision_parameter": 0.3, "rtol": 1e-16},
        {"collision_parameter": 0.3, "rtol": 0.1},
        {"collision_parameter": 0.3, "max_steps": 2},
    ],
)
def test_bad_input_raises(kwargs):
    with pytest.raises(ValueError):
        collision.head_on(**kwargs)


def test_bad_dimensional_input_raises():
    good = (1.0, 1e-5, 80.0, 1e8, 0.3, 0.4, 0.2)
    for k, bad in ((0, 0.0), (1, -1e-5), (3, math.nan), (4, 0.5), (5, 0.0), (6, -0.2)):
        args = list(good)
        args[k] = bad
        with pytest.raises(ValueError):
            collision.head_on_impacts(*args)
    with pytest.raises(ValueError):
        collision.critical_collision_parameter(0.1, xtol=0.5)
    with pytest.raises(ValueError):
        collision.critical_velocity(Particles(surface_energy=0.0))
    with pytest.raises(ValueError):
        collision.critical_velocity("particles")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        collision.head_on_reference(0.0)
