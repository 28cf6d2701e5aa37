"""Scalar JKR contact laws of the adhesive DEM (seed Eqs. 6a, 7, 17–19).

Every function here is a pure scalar function written in plain :mod:`math`, so that the very
same function serves a Python call, an ODE right-hand side and a numba kernel:
``numba.njit(smolagg.jkr.contact_radius_ratio)`` compiles as written (the functions are
registered with :func:`numba.extending.register_jitable`, which returns them unchanged, so that
they may also call one another from compiled code). ``dnsdem`` compiles these functions for its
DEM, and :mod:`smolagg.collision` for the head-on integrator, so the two cannot drift apart.
The functions without branches or :mod:`math` calls (:data:`ARRAY_FUNCTIONS`: pair properties,
JKR scales, η_N and B) also take numpy arrays.

Conventions (``docs/dem-models.md``, contact mechanics):

* overlap δ > 0 in compression; the contact radius ratio â = a/a_0;
* the elastic force P = 4F_C(â³ − â^{3/2}) is **positive when repulsive**;
* pair properties: R_ij = r_i r_j/(r_i + r_j), m_ij = m_i m_j/(m_i + m_j) (the seed paper's
  "m_ij = (m_i + m_j)^{-1}" is a misprint: only the reduced mass reproduces the 2.24 and 3.63
  of seed Eqs. (18)–(19)), 1/E_ij = (1 − σ_i²)/E_i + (1 − σ_j²)/E_j.

Special points of the stable JKR branch (δ/δ_C ≥ −1, â ≥ 6^{-2/3}):

========================================  =================  ===============  ======
state                                     â                  δ/δ_C            P/F_C
========================================  =================  ===============  ======
first touch (contact forms at δ = 0)      (2/3)^{2/3}        0                −8/9
zero load                                 1                  (2/3)·6^{1/3}    0
maximum tension (LAMMPS breaks here)      4^{-1/3}           −0.48075         −1
displacement-controlled break (seed)      6^{-2/3}           −1               −5/9
========================================  =================  ===============  ======
"""

from __future__ import annotations

import math

from numba.extending import register_jitable

__all__ = [
    "ARRAY_FUNCTIONS",
    "A_HAT_BREAK",
    "A_HAT_MAX_TENSION",
    "A_HAT_TOUCH",
    "B_PREFACTOR",
    "FORCE_COEFFICIENT",
    "OVERLAP_RATIO_EQUILIBRIUM",
    "OVERLAP_RATIO_MAX_TENSION",
    "collision_parameter",
    "collision_parameter_identical",
    "contact_radius_ratio",
    "contact_radius_ratio_sqrt_warm",
    "contact_radius_ratio_warm",
    "critical_overlap",
    "effective_modulus",
    "elastic_energy_ratio",
    "equilibrium_contact_radius",
    "hertz_contact_time",
    "hysteresis_loss_ratio",
    "jkr_normal_force",
    "normal_damping_coefficient",
    "normal_elastic_force",
    "normal_elastic_force_ratio",
    "overlap_ratio",
    "pull_off_force",
    "reduced_mass",
    "reduced_radius",
    "sphere_mass",
    "sphere_moment_of_inertia",
]

_CBRT6 = 6.0 ** (1.0 / 3.0)
#: s = â^{1/2} at the displacement-controlled break δ = −δ_C: s_c = 6^{-1/3}.
_S_BREAK = 6.0 ** (-1.0 / 3.0)
#: s at first touch (δ = 0): s_0 = (2/3)^{1/3}.
_S_TOUCH = (2.0 / 3.0) ** (1.0 / 3.0)

#: â at first touch, δ = 0: (2/3)^{2/3} [-].
A_HAT_TOUCH = (2.0 / 3.0) ** (2.0 / 3.0)
#: â at the displacement-controlled break δ = −δ_C (end of the stable branch): 6^{-2/3} [-].
A_HAT_BREAK = 6.0 ** (-2.0 / 3.0)
#: â at the maximum tension P = −F_C (force-controlled pull-off, LAMMPS break): 4^{-1/3} [-].
A_HAT_MAX_TENSION = 4.0 ** (-1.0 / 3.0)
#: δ/δ_C at zero load (â = 1): (2/3)·6^{1/3} = 1.2114 [-].
OVERLAP_RATIO_EQUILIBRIUM = 2.0 / 3.0 * _CBRT6
#: δ/δ_C at the maximum tension, 6^{1/3}(2·4^{-2/3} − (4/3)·4^{-1/6}) = −0.48075 [-].
OVERLAP_RATIO_MAX_TENSION = _CBRT6 * (2.0 * 4.0 ** (-2.0 / 3.0) - 4.0 / 3.0 * 4.0 ** (-1.0 / 6.0))
#: 8F_Cδ_C/(m v²) = FORCE_COEFFICIENT·B², i.e. 2·6^{1/3} = 3.634 (the seed writes 3.63) [-].
#: Seed Eq. (18).
FORCE_COEFFICIENT = 2.0 * _CBRT6
#: B = B_PREFACTOR (E_ij/(ρ_p v²))^{-1/3} (γ/(ρ_p v² r_p))^{5/6} for identical spheres:
#: 4(9π/4)^{5/6}/((8π)^{1/2} 6^{1/3}) = 2.2407 (the seed writes 2.24) [-]. Seed Eq. (19).
B_PREFACTOR = 4.0 * (9.0 * math.pi / 4.0) ** (5.0 / 6.0) / (math.sqrt(8.0 * math.pi) * _CBRT6)


#: Names of the functions that also accept numpy arrays (no branches, no math calls).
ARRAY_FUNCTIONS = (
    "reduced_radius",
    "reduced_mass",
    "effective_modulus",
    "pull_off_force",
    "equilibrium_contact_radius",
    "hertz_contact_time",
    "critical_overlap",
    "normal_damping_coefficient",
    "collision_parameter",
    "collision_parameter_identical",
    "sphere_mass",
    "sphere_moment_of_inertia",
    "hertz_contact_time",
)


# --------------------------------------------------------------------------------------------
# Particle and pair properties
@register_jitable
def sphere_mass(density: float, radius: float) -> float:
    """m = (4/3)πρ_p r_p³ [kg] of a sphere of density ρ_p [kg/m³] and radius r_p [m]."""
    return 4.0 / 3.0 * math.pi * density * radius**3


@register_jitable
def sphere_moment_of_inertia(mass: float, radius: float) -> float:
    """I = (2/5) m r_p² [kg m²] of a solid sphere of mass m [kg] and radius r_p [m]."""
    return 0.4 * mass * radius**2


@register_jitable
def reduced_radius(radius_i: float, radius_j: float) -> float:
    """R_ij = r_i r_j/(r_i + r_j) [m], from the radii [m]. Seed Eq. (6a) text."""
    return radius_i * radius_j / (radius_i + radius_j)


@register_jitable
def reduced_mass(mass_i: float, mass_j: float) -> float:
    """m_ij = m_i m_j/(m_i + m_j) [kg], from the masses [kg].

    Seed Eq. (6a) text, where "(m_i + m_j)^{-1}" is a misprint (``docs/dem-models.md``,
    contact mechanics).
    """
    return mass_i * mass_j / (mass_i + mass_j)


@register_jitable
def effective_modulus(
    youngs_i: float, poisson_i: float, youngs_j: float, poisson_j: float
) -> float:
    """E_ij from 1/E_ij = (1 − σ_i²)/E_i + (1 − σ_j²)/E_j [Pa]; E [Pa], σ [-].

    For identical particles E_ij = E/(2(1 − σ²)).
    """
    return 1.0 / ((1.0 - poisson_i**2) / youngs_i + (1.0 - poisson_j**2) / youngs_j)


# --------------------------------------------------------------------------------------------
# JKR scales
@register_jitable
def pull_off_force(surface_energy: float, reduced_radius: float) -> float:
    """Critical pull-off force F_C = 3πγR_ij [N]; γ [J/m²], R_ij [m]. Seed Eq. (6a) text."""
    return 3.0 * math.pi * surface_energy * reduced_radius


@register_jitable
def equilibrium_contact_radius(
    surface_energy: float, reduced_radius: float, effective_modulus: float
) -> float:
    """Zero-load contact radius a_0 = (9πγR_ij²/E_ij)^{1/3} [m].

    γ [J/m²], R_ij [m], E_ij [Pa]. Seed Eq. (6a) text.
    """
    return (9.0 * math.pi * surface_energy * reduced_radius**2 / effective_modulus) ** (1.0 / 3.0)


@register_jitable
def critical_overlap(
    surface_energy: float, reduced_radius: float, effective_modulus: float
) -> float:
    """Critical overlap δ_C = a_0²/(2·6^{1/3} R_ij) [m]; γ [J/m²], R_ij [m], E_ij [Pa].

    Seed Eq. (7) text; the bond breaks when δ < −δ_C.
    """
    a0 = equilibrium_contact_radius(surface_energy, reduced_radius, effective_modulus)
    return a0 * a0 / (2.0 * _CBRT6 * reduced_radius)


# --------------------------------------------------------------------------------------------
# Overlap ↔ contact radius, seed Eq. (7)
@register_jitable
def overlap_ratio(a_hat: float) -> float:
    """δ/δ_C = 6^{1/3}[2â² − (4/3)â^{1/2}] [-] for â = a/a_0 ≥ 0 [-]. Seed Eq. (7)."""
    return _CBRT6 * (2.0 * a_hat * a_hat - 4.0 / 3.0 * math.sqrt(a_hat))


@register_jitable
def _deflated_residual(t: float, excess: float) -> float:
    # g(s_c + t) with g(s) = 2s⁴ − (4/3)s − D, in the exactly deflated form
    # 2t²(t² + 4s_c t + 6s_c²) − Δ, Δ = D + s_c (no cancellation near the break point s_c).
    return 2.0 * t * t * (t * t + 4.0 * _S_BREAK * t + 6.0 * _S_BREAK * _S_BREAK) - excess


@register_jitable
def _deflated_slope(t: float) -> float:
    # d/dt of _deflated_residual = g'(s) = 8s³ − 4/3 at s = s_c + t.
    return 8.0 * t * t * t + 24.0 * _S_BREAK * t * t + 24.0 * _S_BREAK * _S_BREAK * t


@register_jitable
def _t_upper_bound(excess: float) -> float:
    # Upper bounds of the root t* of 2t²(t² + 4s_c t + 6s_c²) = Δ: the quadratic and the quartic
    # term alone, and the start s0 = 1 + (max(D,0)/2)^{1/4}, which lies above the root.
    d = excess - _S_BREAK
    t_spec = 1.0 + math.sqrt(math.sqrt(max(d, 0.0) / 2.0)) - _S_BREAK
    t_quad = math.sqrt(excess / (12.0 * _S_BREAK * _S_BREAK))
    t_quart = math.sqrt(math.sqrt(excess / 2.0))
    return min(t_spec, t_quad, t_quart)


@register_jitable
def _newton_from_above(t: float, excess: float) -> float:
    # Newton on the convex, increasing residual from a point above the root: the iterates
    # decrease monotonically to the root, so stop as soon as a step fails to decrease t.
    for _ in range(60):
        r = _deflated_residual(t, excess)
        if r <= 0.0:
            break
        slope = _deflated_slope(t)
        if slope <= 0.0:
            break
        t_new = t - r / slope
        if not (t_new < t):
            break
        if t_new <= 0.0:
            t_new = 0.0
        if t - t_new <= 4e-16 * t:
            t = t_new
            break
        t = t_new
    return t


@register_jitable
def contact_radius_ratio(overlap_ratio: float) -> float:
    """â = a/a_0 on the stable JKR branch for a given δ/δ_C ∈ [−1, ∞) [-]. Inverse of Eq. (7).

    With s = â^{1/2} and D = (δ/δ_C)/6^{1/3}, the root of g(s) = 2s⁴ − (4/3)s − D on
    s ≥ s_c = 6^{-1/3} is found by Newton's method from above (``docs/dem-models.md``). The
    iteration runs in the deflated variable t = s − s_c, using the exact identity
    g(s_c + t) = 2t²(t² + 4s_c t + 6s_c²) − Δ with Δ = D + s_c ≥ 0, so that the double root
    at the break point δ = −δ_C (where g′(s_c) = 0) costs no accuracy: δ = −δ_C returns
    exactly 6^{-2/3}. The start is the least of three upper bounds of the root (among them the
    spec's s0 = 1 + (max(D, 0)/2)^{1/4}); Newton then decreases monotonically to the root,
    which is reached to a relative accuracy of about 1e-15 in a handful of iterations.

    Parameters
    ----------
    overlap_ratio : δ/δ_C [-]. Values below −1 lie beyond the break point (no contact) and
        return NaN; NaN returns NaN; +inf returns +inf.
    """
    x = overlap_ratio
    if not (x >= -1.0):
        return math.nan
    if x == math.inf:
        return math.inf
    excess = (x + 1.0) / _CBRT6
    if excess == 0.0:
        return A_HAT_BREAK
    t = _newton_from_above(_t_upper_bound(excess), excess)
    s = _S_BREAK + t
    return s * s


@register_jitable
def contact_radius_ratio_sqrt_warm(overlap_ratio: float, sqrt_a_hat_guess: float) -> float:
    """s = â^{1/2} on the stable branch for δ/δ_C ∈ [−1, ∞), warm-started from a guess of s [-].

    The same Newton iteration as :func:`contact_radius_ratio`, for a time loop that carries s
    (e.g. last step's value) and needs â^{1/2} for the damping. A guess below the root is first
    moved above it by one Newton step (the residual is convex and increasing in s); a guess
    that is invalid (s ≤ 6^{-1/3}) or lands far above is replaced by the safe upper bound, so the
    iteration stays monotone from above whatever the guess. NaN below δ/δ_C = −1.
    """
    x = overlap_ratio
    if not (x >= -1.0):
        return math.nan
    if x == math.inf:
        return math.inf
    excess = (x + 1.0) / _CBRT6
    if excess == 0.0:
        return _S_BREAK
    tg = sqrt_a_hat_guess - _S_BREAK
    if tg > 0.0:
        r = _deflated_residual(tg, excess)
        if r < 0.0:
            # below the root: one Newton step of a convex increasing function lands above it
            t1 = tg - r / _deflated_slope(tg)
            t = t1 if t1 <= 4.0 * tg + 1.0 else min(t1, _t_upper_bound(excess))
        else:
            t = tg
    else:
        t = _t_upper_bound(excess)
    return _S_BREAK + _newton_from_above(t, excess)


@register_jitable
def contact_radius_ratio_warm(overlap_ratio: float, a_hat_guess: float) -> float:
    """â(δ/δ_C) as :func:`contact_radius_ratio`, warm-started from a previous â [-].

    For a time loop (e.g. last step's â as the guess); see
    :func:`contact_radius_ratio_sqrt_warm`, of which this is the square.
    """
    if not (a_hat_guess > 0.0):
        a_hat_guess = 0.0
    s = contact_radius_ratio_sqrt_warm(overlap_ratio, math.sqrt(a_hat_guess))
    return s * s


# --------------------------------------------------------------------------------------------
# Forces and energies, seed Eq. (6a)
@register_jitable
def normal_elastic_force_ratio(a_hat: float) -> float:
    """P/F_C = 4(â³ − â^{3/2}) [-], positive when repulsive, for â [-]. Seed Eq. (6a)."""
    return 4.0 * (a_hat * a_hat * a_hat - a_hat * math.sqrt(a_hat))


@register_jitable
def normal_elastic_force(a_hat: float, pull_off_force: float) -> float:
    """JKR elastic normal force P = 4F_C(â³ − â^{3/2}) [N], positive when repulsive.

    â [-], F_C [N]. Seed Eq. (6a) (the force on particle i is −P n_ij).
    """
    return pull_off_force * normal_elastic_force_ratio(a_hat)


@register_jitable
def jkr_normal_force(overlap: float, critical_overlap: float, pull_off_force: float) -> float:
    """P(δ) on the stable branch [N] for an overlap δ [m] ≥ −δ_C, δ_C [m], F_C [N].

    Seed Eqs. (6a) and (7). Beyond the break (δ < −δ_C) there is no contact: returns 0.
    The state machine (no force on approach for δ < 0) is the caller's business.
    """
    x = overlap / critical_overlap
    if x < -1.0:
        return 0.0
    return normal_elastic_force(contact_radius_ratio(x), pull_off_force)


@register_jitable
def _energy_poly(s: float) -> float:
    # ∫ (s⁶ − s³)(8s³ − 4/3) ds = (4/5)s¹⁰ − (4/3)s⁷ + (1/3)s⁴, s = â^{1/2}.
    s4 = s * s * s * s
    s3 = s * s * s
    return s4 * (0.8 * s3 * s3 - 4.0 / 3.0 * s3 + 1.0 / 3.0)


@register_jitable
def elastic_energy_ratio(a_hat: float) -> float:
    """V/(F_C δ_C) = ∫_0^δ P dδ′ /(F_C δ_C) on the stable branch, from first touch [-].

    The work done against the elastic force from δ = 0 (â = (2/3)^{2/3}) to the state with
    contact radius ratio â [-]. With s = â^{1/2}, dδ/δ_C = 6^{1/3}(8s³ − 4/3) ds, so
    V/(F_C δ_C) = 4·6^{1/3}[Q(s) − Q(s_0)] with Q(s) = (4/5)s¹⁰ − (4/3)s⁷ + (1/3)s⁴.
    Seed Eqs. (6a), (7).
    """
    return 4.0 * _CBRT6 * (_energy_poly(math.sqrt(a_hat)) - _energy_poly(_S_TOUCH))


@register_jitable
def hysteresis_loss_ratio(break_a_hat: float) -> float:
    """W/(F_C δ_C): work to pull a contact from first touch (δ = 0) to its break [-].

    ``break_a_hat`` is â at the break: :data:`A_HAT_BREAK` (δ = −δ_C, seed/Marshall; gives
    W = 0.9355 F_C δ_C) or :data:`A_HAT_MAX_TENSION` (LAMMPS). With no damping this is the
    energy lost per collision (the approach at δ < 0 feels no force). Seed Eqs. (6a), (7).
    """
    return elastic_energy_ratio(break_a_hat)


# --------------------------------------------------------------------------------------------
# Damping and the collision parameter, seed Eqs. (6a), (17)–(19)
@register_jitable
def normal_damping_coefficient(
    alpha: float, reduced_mass: float, contact_radius: float, effective_modulus: float
) -> float:
    """η_N = 2α(m_ij a E_ij/3)^{1/2} [kg/s]. Seed Eq. (6a) text.

    α [-], m_ij [kg] (reduced mass), contact radius a [m], E_ij [Pa]. Equivalently
    η_N = α(m_ij k_N)^{1/2} with k_N = (4/3)E_ij a.
    """
    return 2.0 * alpha * (reduced_mass * contact_radius * effective_modulus / 3.0) ** 0.5


@register_jitable
def collision_parameter(
    normal_velocity: float,
    reduced_mass: float,
    reduced_radius: float,
    effective_modulus: float,
    surface_energy: float,
) -> float:
    """B = 2(a_0 E_ij/(3m_ij))^{1/2} δ_C/v for a pair [-]. Seed Eqs. (18)–(19).

    With δ̂ = δ/δ_C and t̂ = t v/δ_C, m_ij δ̈ + η_N δ̇ + P = 0 becomes
    δ̂″ + Bαâ^{1/2}δ̂′ + 2·6^{1/3}B²(â³ − â^{3/2}) = 0 (seed Eq. 18). For identical spheres
    (m_ij = m/2) this is seed Eq. (17)'s B = 4(a_0E_ij/(6m))^{1/2}δ_C/v.

    Parameters
    ----------
    normal_velocity : v_cn [m/s], approach speed at first touch (> 0)
    reduced_mass : m_ij [kg]; reduced_radius : R_ij [m]; effective_modulus : E_ij [Pa];
    surface_energy : γ [J/m²]
    """
    a0 = equilibrium_contact_radius(surface_energy, reduced_radius, effective_modulus)
    dc = critical_overlap(surface_energy, reduced_radius, effective_modulus)
    return 2.0 * (a0 * effective_modulus / (3.0 * reduced_mass)) ** 0.5 * dc / normal_velocity


@register_jitable
def collision_parameter_identical(
    normal_velocity: float,
    radius: float,
    density: float,
    effective_modulus: float,
    surface_energy: float,
) -> float:
    """B = 2.2407 (E_ij/(ρ_p v²))^{-1/3} (γ/(ρ_p v² r_p))^{5/6} for identical spheres [-].

    Seed Eq. (19), with the prefactor :data:`B_PREFACTOR` kept exact. v [m/s], r_p [m],
    ρ_p [kg/m³], E_ij [Pa], γ [J/m²].
    """
    v2 = normal_velocity * normal_velocity
    stiffness = effective_modulus / (density * v2)
    adhesion = surface_energy / (density * v2 * radius)
    return B_PREFACTOR * stiffness ** (-1.0 / 3.0) * adhesion ** (5.0 / 6.0)


@register_jitable
def hertz_contact_time(
    normal_velocity: float, reduced_mass: float, reduced_radius: float, effective_modulus: float
) -> float:
    """Hertz (non-adhesive, undamped) contact duration t_c = 2.87(m_ij²/(R_ij E_ij² v))^{1/5} [s].

    v [m/s] impact speed (> 0), m_ij [kg], R_ij [m], E_ij [Pa]. The DEM uses it to check that a
    collision is resolved by enough collision steps (``docs/dem-models.md``, time steps).
    """
    m = reduced_mass
    e = effective_modulus
    return 2.87 * (m * m / (reduced_radius * e * e * normal_velocity)) ** 0.2
