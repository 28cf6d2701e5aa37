"""Head-on collision of two identical adhesive spheres: seed Eqs. (17)–(19).

The overlap δ of a head-on JKR collision obeys seed Eq. (17); with δ̂ = δ/δ_C and
t̂ = t v_cn/δ_C it becomes the one-parameter-pair problem of seed Eq. (18)

    δ̂″ + Bα â^{1/2} δ̂′ + 2·6^{1/3} B² (â³ − â^{3/2}) = 0,   δ̂(0) = 0,  δ̂′(0) = 1,

with â(δ̂) the stable-branch inverse of seed Eq. (7) (:func:`smolagg.jkr.contact_radius_ratio`)
and B of seed Eq. (19). Contact forms at δ̂ = 0 (no force before) and is kept, on the stable
JKR branch, until δ̂ < −1 (``break_rule="jkr"``, seed/Marshall), or until the force maximum
δ̂ = −0.48075 (``break_rule="force-max"``, the LAMMPS convention).

Method
------
Dormand–Prince 5(4) with error control on (δ̂, δ̂′) and the viscous dissipation integrated as a
third component; the JKR law is called through the compiled scalar functions of
:mod:`smolagg.jkr` (the same ones ``dnsdem`` compiles), with â warm-started from the step start.
The step adapts to the local contact frequency, which for large B is ≈ B (a stiff, fast
oscillation): the work per collision is independent of B (about 90–480 steps over
B ∈ [1e-3, 1e8], α ∈ [0, 2]). The damping rate is at most of the order of that frequency for
α ≲ 2, so an explicit method is not stability-limited there; for α ≫ 2 (over-damped creep) the
step count grows (≈ 2e3 at α = 10, 5e4 at α = 100) but stays bounded by ``max_steps``.
Events (first compression peak δ̂′ = 0, outward turning point, break δ̂ = δ̂_b) are located by
taking the Runge–Kutta step of exactly the length that lands on them (regula falsi on the step
length), so they carry the method's full order; a step whose end hides a break crossing
(overshoot and turn back within one step) is caught at its turning point.

**Bounded work.** With U(δ̂) the elastic potential measured from first touch (closed form,
:func:`smolagg.jkr.elastic_energy_ratio`), the attractive part of the stable branch has U
decreasing from δ̂_b into the well. Energy only decreases, so once ½δ̂′² + U < U(δ̂_b) the pair
can never reach the break: it sticks. This is certain at latest at the first outward turning
point (or, for an over-damped creep into the well, after a finite time), so an integration
covers at most one compression and one decompression. The turning point itself is also taken
as proof of capture, so that round-off in the energy can never keep an undamped pair that sits
exactly at B_c oscillating in the well. With α = 0 and no damping the energy
balance gives e = (1 − (B/B_c)²)^{1/2} and B_c = (2/(2·6^{1/3} W))^{1/2}, W = 0.9355 (the tests'
analytic twin).

Energies are fractions of the impact kinetic energy ½ m_ij v_cn²: ``restitution**2 +
viscous_loss + adhesive_loss = 1``. For a rebound, ``adhesive_loss`` is the JKR hysteresis
(the work to pull the contact from first touch to its break, (B/B_c(0))²). For a capture it is
the part of the impact energy that the dashpot had not dissipated by the end of the
integration (first compression peak, or the capture decision if later): it is held as
oscillation energy in the adhesive well.
"""

from __future__ import annotations

import functools
import logging
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
from numba import njit

from smolagg import jkr
from smolagg._checks import choice, non_negative, positive
from smolagg._jit import JIT
from smolagg.params import Particles

__all__ = [
    "BREAK_RULES",
    "HeadOnResult",
    "break_overlap_ratio",
    "critical_collision_parameter",
    "critical_collision_parameter_undamped",
    "critical_velocity",
    "critical_velocity_from_properties",
    "head_on",
    "head_on_impacts",
    "head_on_reference",
]

log = logging.getLogger(__name__)

#: Break rules: "jkr" breaks at δ = −δ_C (seed, Marshall 2009); "force-max" breaks at the
#: maximum tension δ = −0.48075 δ_C, â = 4^{-1/3} (LAMMPS ``jkr``).
BREAK_RULES: dict[str, float] = {"jkr": jkr.A_HAT_BREAK, "force-max": jkr.A_HAT_MAX_TENSION}

_K = jkr.FORCE_COEFFICIENT
_STATUS_OK = 0
_STATUS_STEP_LIMIT = 1
_STATUS_STEP_UNDERFLOW = 2
_STATUS_NAMES = {0: "ok", 1: "step limit reached", 2: "step size underflow"}

# Dormand–Prince 5(4) tableau.
_C2, _C3, _C4, _C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0
_A64, _A65 = 49.0 / 176.0, -5103.0 / 18656.0
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
# Error weights b − b̂ (5th minus embedded 4th order).
_E1, _E3, _E4 = 71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0
_E5, _E6, _E7 = -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0


def break_overlap_ratio(break_rule: str = "jkr") -> float:
    """δ̂_b = δ_b/δ_C at which contact breaks under ``break_rule`` [-] (−1 or −0.48075)."""
    rule = choice("break_rule", break_rule, BREAK_RULES)
    return jkr.overlap_ratio(BREAK_RULES[rule])


def critical_collision_parameter_undamped(break_rule: str = "jkr") -> float:
    """B_c(α = 0) = (2/(2·6^{1/3} W))^{1/2} [-], W = :func:`smolagg.jkr.hysteresis_loss_ratio`.

    0.76698 for ``"jkr"``, 1.09139 for ``"force-max"``. Energy balance of seed Eq. (18).
    """
    rule = choice("break_rule", break_rule, BREAK_RULES)
    return math.sqrt(2.0 / (_K * jkr.hysteresis_loss_ratio(BREAK_RULES[rule])))


# --------------------------------------------------------------------------------------------
# Compiled kernel
@njit(**JIT)
def _rhs(d, w, ba, kb2, s_guess):
    # Seed Eq. (18) as a first-order system; s = â^{1/2} (returned for the next warm start).
    x = d if d > -1.0 else -1.0
    s = jkr.contact_radius_ratio_sqrt_warm(x, s_guess)
    a = s * s
    damp = ba * s
    dw = -damp * w - kb2 * (a * a * a - a * s)
    return w, dw, damp * w * w, s


@njit(**JIT)
def _dp_step(d, w, ev, h, k1d, k1w, k1e, a0, ba, kb2):
    # One Dormand–Prince step from (δ̂, δ̂′, viscous energy); a0 is the warm-start s = â^{1/2}.
    # Returns the new state, the FSAL derivative, s at the new state and the error terms.
    k2d, k2w, _k2e, _s = _rhs(d + h * _A21 * k1d, w + h * _A21 * k1w, ba, kb2, a0)
    k3d, k3w, k3e, _s = _rhs(
        d + h * (_A31 * k1d + _A32 * k2d), w + h * (_A31 * k1w + _A32 * k2w), ba, kb2, a0
    )
    k4d, k4w, k4e, _s = _rhs(
        d + h * (_A41 * k1d + _A42 * k2d + _A43 * k3d),
        w + h * (_A41 * k1w + _A42 * k2w + _A43 * k3w),
        ba,
        kb2,
        a0,
    )
    k5d, k5w, k5e, _s = _rhs(
        d + h * (_A51 * k1d + _A52 * k2d + _A53 * k3d + _A54 * k4d),
        w + h * (_A51 * k1w + _A52 * k2w + _A53 * k3w + _A54 * k4w),
        ba,
        kb2,
        a0,
    )
    k6d, k6w, k6e, _s = _rhs(
        d + h * (_A61 * k1d + _A62 * k2d + _A63 * k3d + _A64 * k4d + _A65 * k5d),
        w + h * (_A61 * k1w + _A62 * k2w + _A63 * k3w + _A64 * k4w + _A65 * k5w),
        ba,
        kb2,
        a0,
    )
    dn = d + h * (_B1 * k1d + _B3 * k3d + _B4 * k4d + _B5 * k5d + _B6 * k6d)
    wn = w + h * (_B1 * k1w + _B3 * k3w + _B4 * k4w + _B5 * k5w + _B6 * k6w)
    en = ev + h * (_B1 * k1e + _B3 * k3e + _B4 * k4e + _B5 * k5e + _B6 * k6e)
    k7d, k7w, k7e, an = _rhs(dn, wn, ba, kb2, a0)
    errd = h * (_E1 * k1d + _E3 * k3d + _E4 * k4d + _E5 * k5d + _E6 * k6d + _E7 * k7d)
    errw = h * (_E1 * k1w + _E3 * k3w + _E4 * k4w + _E5 * k5w + _E6 * k6w + _E7 * k7w)
    return dn, wn, en, k7d, k7w, k7e, an, errd, errw


@njit(**JIT)
def _potential(a, kb2):
    # U(δ̂) = 2·6^{1/3}B² ∫_0^δ̂ (â³ − â^{3/2}) dδ̂′ = (KB²/4)·V/(F_C δ_C).
    return 0.25 * kb2 * jkr.elastic_energy_ratio(a)


@njit(**JIT)
def _land_on_event(d, w, ev, h, k1d, k1w, k1e, a0, ba, kb2, which, d_break, g0, g1):
    # Regula falsi (Illinois) on the step length so that one RK step lands on g = 0, where
    # g = δ̂′ (which = 0, the compression peak), g = δ̂ − δ̂_b (which = 1, the break) or
    # g = −δ̂′ (which = 2, the outward turning point). g0 > 0 at h = 0 and g1 <= 0 at h.
    lo, hi = 0.0, h
    glo, ghi = g0, g1
    side = 0
    best = hi
    for _ in range(60):
        hm = (lo * ghi - hi * glo) / (ghi - glo)
        if not (lo < hm < hi):
            hm = 0.5 * (lo + hi)
        res = _dp_step(d, w, ev, hm, k1d, k1w, k1e, a0, ba, kb2)
        if which == 0:
            gm = res[1]
        elif which == 1:
            gm = res[0] - d_break
        else:
            gm = -res[1]
        if gm > 0.0:
            lo, glo = hm, gm
            if side == 1:
                ghi *= 0.5
            side = 1
        else:
            hi, ghi = hm, gm
            best = hm
            if side == -1:
                glo *= 0.5
            side = -1
        if gm == 0.0 or hi - lo <= 1e-15 * (1.0 + hi):
            break
    return best


@njit(**JIT)
def _integrate(b, alpha, d_break, a_break, rtol, max_steps):
    """One head-on collision; returns (stuck, e, t_contact, d_max, viscous, adhesive,
    t_decide, n_steps, status, energy_error)."""
    ba = b * alpha
    kb2 = _K * b * b
    u_break = _potential(a_break, kb2)
    atol = 1e-3 * rtol
    d, w, ev, t = 0.0, 1.0, 0.0, 0.0
    k1d, k1w, k1e, sq = _rhs(d, w, ba, kb2, math.sqrt(jkr.A_HAT_TOUCH))
    # initial step from the larger of the approach and the well time scales
    h = 1e-2 / (1.0 + b + b * alpha)
    peak_passed = False
    d_max = 0.0
    stuck = False
    t_decide = math.nan
    status = _STATUS_STEP_LIMIT
    n = 0
    e = 0.0
    t_contact = math.inf
    while n < max_steps:
        n += 1
        dn, wn, en, k7d, k7w, k7e, an, errd, errw = _dp_step(
            d, w, ev, h, k1d, k1w, k1e, sq, ba, kb2
        )
        scd = atol + rtol * max(abs(d), abs(dn))
        scw = atol + rtol * max(abs(w), abs(wn), 1.0)
        err = math.sqrt(0.5 * ((errd / scd) ** 2 + (errw / scw) ** 2))
        if not (err <= 1.0):
            if not math.isfinite(err):
                fac = 0.1
            else:
                fac = max(0.1, 0.9 * err**-0.2)
            h *= fac
            if h < 1e-14 * (1.0 + t):
                status = _STATUS_STEP_UNDERFLOW
                break
            continue
        fac_next = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err**-0.2))
        # events inside the accepted step: first compression peak, then the break
        if not peak_passed and wn <= 0.0 < w:
            hp = _land_on_event(d, w, ev, h, k1d, k1w, k1e, sq, ba, kb2, 0, d_break, w, wn)
            dn, wn, en, k7d, k7w, k7e, an, errd, errw = _dp_step(
                d, w, ev, hp, k1d, k1w, k1e, sq, ba, kb2
            )
            if wn > 0.0:
                wn = 0.0
            peak_passed = True
            d_max = max(d_max, dn)
            t += hp
            d, w, ev, sq = dn, wn, en, an
            k1d, k1w, k1e = k7d, k7w, k7e
            continue
        if peak_passed and w < 0.0 <= wn and not dn < d_break:
            # outward turning point inside the step: land on it; if the overlap went below
            # δ̂_b before it, the contact broke on the way (a crossing that the step end hides)
            ht = _land_on_event(d, w, ev, h, k1d, k1w, k1e, sq, ba, kb2, 2, d_break, -w, -wn)
            dt_, wt_, et_, k7d, k7w, k7e, at_, errd, errw = _dp_step(
                d, w, ev, ht, k1d, k1w, k1e, sq, ba, kb2
            )
            if dt_ < d_break:
                h = ht
                dn = dt_
            else:
                t += ht
                d, w, ev, sq = dt_, max(wt_, 0.0), et_, at_
                k1d, k1w, k1e = k7d, k7w, k7e
                if not stuck:
                    stuck = True
                    t_decide = t
                status = _STATUS_OK
                break
        if dn < d_break:
            hb = _land_on_event(
                d, w, ev, h, k1d, k1w, k1e, sq, ba, kb2, 1, d_break, d - d_break, dn - d_break
            )
            dn, wn, en, k7d, k7w, k7e, an, errd, errw = _dp_step(
                d, w, ev, hb, k1d, k1w, k1e, sq, ba, kb2
            )
            t += hb
            d, w, ev = dn, wn, en
            e = abs(w)
            t_contact = t
            t_decide = t
            status = _STATUS_OK
            break
        t += h
        d, w, ev, sq = dn, wn, en, an
        k1d, k1w, k1e = k7d, k7w, k7e
        d_max = max(d_max, d)
        kin = 0.5 * w * w
        if kin + _potential(sq * sq, kb2) < u_break:
            if not stuck:
                stuck = True
                t_decide = t
            if peak_passed or kin <= 1e-14 * (1.0 + abs(_potential(sq * sq, kb2))):
                status = _STATUS_OK
                break
        h *= fac_next
    if status != _STATUS_OK and not stuck:
        # undecided at the work limit: decide by the energy criterion (never reached in tests)
        a_now = jkr.contact_radius_ratio(max(d, -1.0))
        stuck = 0.5 * w * w + _potential(a_now, kb2) < u_break
        if math.isnan(t_decide):
            t_decide = t
    viscous = 2.0 * ev
    if stuck:
        adhesive = 1.0 - viscous
        e = 0.0
        t_contact = math.inf
        a_now = jkr.contact_radius_ratio(max(d, -1.0))
        u2 = 2.0 * _potential(a_now, kb2)
        energy_error = abs(w * w + u2 + viscous - 1.0) / (1.0 + w * w + abs(u2) + viscous)
    else:
        adhesive = 2.0 * u_break
        energy_error = abs(e * e + viscous + adhesive - 1.0)
    return stuck, e, t_contact, d_max, viscous, adhesive, t_decide, n, status, energy_error


@njit(**JIT)
def _integrate_many(b, alpha, d_break, a_break, rtol, max_steps, out_f, out_i):
    # out_f[:, k]: e, t_contact, d_max, viscous, adhesive, t_decide, energy_error
    # out_i[:, k]: stuck, n_steps, status
    for k in range(b.size):
        r = _integrate(b[k], alpha[k], d_break, a_break, rtol, max_steps)
        out_i[k, 0] = 1 if r[0] else 0
        out_f[k, 0] = r[1]
        out_f[k, 1] = r[2]
        out_f[k, 2] = r[3]
        out_f[k, 3] = r[4]
        out_f[k, 4] = r[5]
        out_f[k, 5] = r[6]
        out_i[k, 1] = r[7]
        out_i[k, 2] = r[8]
        out_f[k, 6] = r[9]


@njit(**JIT)
def _critical_b(alpha, d_break, a_break, b_undamped, rtol, xtol, max_steps):
    # Bisection in log B on the outcome: stick iff B > B_c. B_c(α) <= B_c(0) since damping
    # only removes energy, so B_c(0)(1 + 1e-9) sticks; the lower end is found by halving.
    hi = b_undamped * (1.0 + 1e-9)
    lo = 0.5 * b_undamped
    for _ in range(200):
        if not _integrate(lo, alpha, d_break, a_break, rtol, max_steps)[0]:
            break
        hi = lo
        lo *= 0.5
    for _ in range(200):
        if hi / lo - 1.0 <= xtol:
            break
        mid = math.sqrt(lo * hi)
        if _integrate(mid, alpha, d_break, a_break, rtol, max_steps)[0]:
            hi = mid
        else:
            lo = mid
    return math.sqrt(lo * hi)


@njit(**JIT)
def _critical_b_many(alpha, d_break, a_break, b_undamped, rtol, xtol, max_steps, out):
    for k in range(alpha.size):
        out[k] = _critical_b(alpha[k], d_break, a_break, b_undamped, rtol, xtol, max_steps)


# --------------------------------------------------------------------------------------------
# Result object
@dataclass(frozen=True)
class HeadOnResult:
    """Outcomes of head-on collisions (arrays of the broadcast input shape).

    Attributes
    ----------
    collision_parameter : B [-] (seed Eq. 19)
    damping : α [-]
    stuck : bool, the pair sticks (captured in the adhesive well)
    restitution : e = |δ̇ at break|/v_cn [-]; 0 for a capture
    contact_duration : time from first touch to break [δ_C/v_cn]; inf for a capture
    max_overlap : δ_max/δ_C [-], the first compression peak
    viscous_loss, adhesive_loss : dissipated fractions of ½ m_ij v_cn² [-] (module docstring)
    decision_time : t̂ when the outcome was certain [δ_C/v_cn]
    energy_error : error of the energy balance of the integrated state, relative to its
        largest term (for a rebound |e² + viscous_loss + adhesive_loss − 1|) [-]
    n_steps : accepted + rejected Runge–Kutta steps; status : 0 ok, 1 step limit, 2 underflow
    break_rule : "jkr" or "force-max"
    overlap_scale : δ_C [m] (NaN for dimensionless calls)
    time_scale : δ_C/v_cn [s] (NaN for dimensionless calls)
    wall_time : seconds spent in the compiled kernel
    """

    collision_parameter: np.ndarray
    damping: np.ndarray
    stuck: np.ndarray
    restitution: np.ndarray
    contact_duration: np.ndarray
    max_overlap: np.ndarray
    viscous_loss: np.ndarray
    adhesive_loss: np.ndarray
    decision_time: np.ndarray
    energy_error: np.ndarray
    n_steps: np.ndarray
    status: np.ndarray
    break_rule: str
    overlap_scale: np.ndarray
    time_scale: np.ndarray
    wall_time: float

    @property
    def contact_duration_si(self) -> np.ndarray:
        """Contact duration [s] (inf for a capture; NaN without dimensional scales)."""
        return self.contact_duration * self.time_scale

    @property
    def max_overlap_si(self) -> np.ndarray:
        """Maximum overlap [m] (NaN without dimensional scales)."""
        return self.max_overlap * self.overlap_scale

    @property
    def ok(self) -> bool:
        """True if every collision finished with status 0."""
        return bool(np.all(self.status == _STATUS_OK))


def _check_rtol(rtol: float) -> float:
    r = positive("rtol", rtol)
    if not (1e-13 <= r <= 1e-3):
        raise ValueError(f"rtol must be in [1e-13, 1e-3], got {r!r}")
    return r


def _check_max_steps(max_steps: int) -> int:
    if int(max_steps) != max_steps or max_steps < 10:
        raise ValueError(f"max_steps must be an integer >= 10, got {max_steps!r}")
    return int(max_steps)


def _finite_array(name: str, values: object, *, allow_zero: bool) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real numbers, got {values!r}") from None
    bad = ~np.isfinite(a) | ((a < 0) if allow_zero else (a <= 0))
    if np.any(bad):
        rng = "[0, inf)" if allow_zero else "(0, inf)"
        raise ValueError(f"{name} must contain finite values in {rng}")
    return a


def head_on(
    collision_parameter: object,
    damping: object = 0.0,
    *,
    break_rule: str = "jkr",
    rtol: float = 1e-10,
    max_steps: int = 200_000,
) -> HeadOnResult:
    """Integrate seed Eq. (18) for arrays of B and α (broadcast together).

    Parameters
    ----------
    collision_parameter : B [-], finite and > 0 (seed Eq. 19). Tested for 1e-3 … 1e3.
    damping : α [-], finite and ≥ 0. Tested for 0 … 2.
    break_rule : "jkr" (break at δ = −δ_C) or "force-max" (δ = −0.48075 δ_C, LAMMPS).
    rtol : relative tolerance of the Runge–Kutta step control, in [1e-13, 1e-3].
    max_steps : bound on the Runge–Kutta steps of one collision (never reached in the tests;
        if it is, ``status`` is 1 and the outcome is decided by the energy criterion).
    """
    rule = choice("break_rule", break_rule, BREAK_RULES)
    b = _finite_array("collision_parameter", collision_parameter, allow_zero=False)
    al = _finite_array("damping", damping, allow_zero=True)
    rtol = _check_rtol(rtol)
    max_steps = _check_max_steps(max_steps)
    b, al = np.broadcast_arrays(b, al)
    shape = b.shape
    bf = np.ascontiguousarray(b, dtype=np.float64).ravel()
    af = np.ascontiguousarray(al, dtype=np.float64).ravel()
    out_f = np.empty((bf.size, 7))
    out_i = np.empty((bf.size, 3), dtype=np.int64)
    a_break = BREAK_RULES[rule]
    t0 = time.perf_counter()
    _integrate_many(bf, af, jkr.overlap_ratio(a_break), a_break, rtol, max_steps, out_f, out_i)
    wall = time.perf_counter() - t0
    bad = out_i[:, 2] != _STATUS_OK
    if np.any(bad):
        log.warning(
            "head_on: %d of %d collisions did not finish cleanly (%s)",
            int(bad.sum()),
            bf.size,
            ", ".join(sorted({_STATUS_NAMES[int(s)] for s in out_i[bad, 2]})),
        )
    nan = np.full(shape, np.nan)
    return HeadOnResult(
        collision_parameter=b.copy(),
        damping=al.copy(),
        stuck=out_i[:, 0].astype(bool).reshape(shape),
        restitution=out_f[:, 0].reshape(shape),
        contact_duration=out_f[:, 1].reshape(shape),
        max_overlap=out_f[:, 2].reshape(shape),
        viscous_loss=out_f[:, 3].reshape(shape),
        adhesive_loss=out_f[:, 4].reshape(shape),
        decision_time=out_f[:, 5].reshape(shape),
        energy_error=out_f[:, 6].reshape(shape),
        n_steps=out_i[:, 1].reshape(shape),
        status=out_i[:, 2].reshape(shape),
        break_rule=rule,
        overlap_scale=nan,
        time_scale=nan.copy(),
        wall_time=wall,
    )


def _pair_scales(velocity, radius, density, youngs_modulus, poisson_ratio, surface_energy):
    v = _finite_array("velocity", velocity, allow_zero=False)
    r = _finite_array("radius", radius, allow_zero=False)
    rho = _finite_array("density", density, allow_zero=False)
    E = _finite_array("youngs_modulus", youngs_modulus, allow_zero=False)
    nu = np.asarray(poisson_ratio, dtype=float)
    if np.any(~np.isfinite(nu) | (nu <= -1.0) | (nu >= 0.5)):
        raise ValueError("poisson_ratio must contain values in (-1, 0.5)")
    g = _finite_array("surface_energy", surface_energy, allow_zero=False)
    v, r, rho, E, nu, g = np.broadcast_arrays(v, r, rho, E, nu, g)
    # identical spheres, with the array-capable laws of smolagg.jkr
    e_ij = jkr.effective_modulus(E, nu, E, nu)
    r_ij = jkr.reduced_radius(r, r)
    mass = jkr.sphere_mass(rho, r)
    m_ij = jkr.reduced_mass(mass, mass)
    dc = jkr.critical_overlap(g, r_ij, e_ij)
    b = jkr.collision_parameter(v, m_ij, r_ij, e_ij, g)
    return b, dc, dc / v


def head_on_impacts(
    velocity: object,
    radius: object,
    density: object,
    youngs_modulus: object,
    poisson_ratio: object,
    surface_energy: object,
    damping: object,
    *,
    break_rule: str = "jkr",
    rtol: float = 1e-10,
    max_steps: int = 200_000,
) -> HeadOnResult:
    """Head-on collisions of identical spheres given in SI (arrays broadcast together).

    B follows from seed Eq. (17) as in :func:`smolagg.jkr.collision_parameter` with
    m_ij = m/2, R_ij = r_p/2, E_ij = E/(2(1 − σ²)); the result carries δ_C [m] and δ_C/v [s]
    so that ``contact_duration_si`` and ``max_overlap_si`` are dimensional.

    Parameters
    ----------
    velocity : v_cn [m/s] > 0; radius : r_p [m]; density : ρ_p [kg/m³];
    youngs_modulus : E [Pa]; poisson_ratio : σ [-] in (−1, 0.5); surface_energy : γ [J/m²] > 0;
    damping : α [-] ≥ 0; break_rule, rtol, max_steps : as in :func:`head_on`.
    """
    b, dc, ts = _pair_scales(
        velocity, radius, density, youngs_modulus, poisson_ratio, surface_energy
    )
    al = _finite_array("damping", damping, allow_zero=True)
    b, al, dc, ts = np.broadcast_arrays(b, al, dc, ts)
    res = head_on(b, al, break_rule=break_rule, rtol=rtol, max_steps=max_steps)
    return HeadOnResult(
        **{
            **res.__dict__,
            "overlap_scale": np.array(dc, dtype=float),
            "time_scale": np.array(ts, dtype=float),
        }
    )


def critical_collision_parameter(
    damping: object = 0.0,
    *,
    break_rule: str = "jkr",
    xtol: float = 1e-8,
    rtol: float = 1e-11,
) -> np.ndarray | float:
    """Critical B_c(α): head-on collisions stick iff B > B_c [-] (seed Eqs. 18, 19).

    Bracketing (B_c(0) from the energy balance sticks; halving until a rebound) and bisection
    in log B on the integrated outcome until the bracket is within ``xtol`` (relative). The
    integration tolerance ``rtol`` must be finer than ``xtol``: near B_c the outcome turns on
    the last few parts in 1/rtol of the energy. Values for ``"jkr"``: 0.7670 (α = 0), 0.5020
    (0.1), 0.2739 (0.3), 0.0485 (1), as in ``docs/dem-models.md`` (head-on collisions).

    Parameters
    ----------
    damping : α [-] ≥ 0, scalar or array; break_rule : "jkr" or "force-max";
    xtol : relative width of the final bracket, in [1e-12, 1e-2]; rtol : as in :func:`head_on`.
    """
    rule = choice("break_rule", break_rule, BREAK_RULES)
    x = positive("xtol", xtol)
    if not (1e-12 <= x <= 1e-2):
        raise ValueError(f"xtol must be in [1e-12, 1e-2], got {x!r}")
    rtol = _check_rtol(rtol)
    al = _finite_array("damping", damping, allow_zero=True)
    if al.ndim == 0:  # one material asked again and again (a design sweep): kept
        out = np.array([_critical_b_scalar(float(al), rule, x, rtol)])
    else:
        out = _critical_b_array(al, rule, x, rtol)
    # the bracket's lower end, B_c(0) 2^-200, still stuck: no rebound at any resolvable B
    floor = critical_collision_parameter_undamped(rule) * 2.0**-199
    if np.any(out <= floor):
        worst = float(np.ravel(al)[np.ravel(out) <= floor].min())
        warnings.warn(
            f"damping α = {worst:g} (and any larger) is past the range where a head-on "
            f"collision can rebound: B_c < {floor:.2g}, the bisection floor, is returned as an "
            f"upper bound and every head-on collision sticks (break_rule {rule!r})",
            UserWarning,
            stacklevel=2,
        )
    return float(out[0]) if al.ndim == 0 else out


@functools.lru_cache(maxsize=128)
def _critical_b_scalar(alpha: float, rule: str, xtol: float, rtol: float) -> float:
    return float(_critical_b_array(np.asarray(alpha), rule, xtol, rtol)[0])


def _critical_b_array(al: np.ndarray, rule: str, x: float, rtol: float) -> np.ndarray:
    """B_c for every α of ``al`` (the shape of ``al``; flat for a scalar)."""
    af = np.ascontiguousarray(al, dtype=np.float64).ravel()
    out = np.empty(af.size)
    a_break = BREAK_RULES[rule]
    _critical_b_many(
        af,
        jkr.overlap_ratio(a_break),
        a_break,
        critical_collision_parameter_undamped(rule),
        rtol,
        x,
        200_000,
        out,
    )
    return out.reshape(al.shape) if al.ndim else out


def critical_velocity_from_properties(
    radius: object,
    density: object,
    youngs_modulus: object,
    poisson_ratio: object,
    surface_energy: object,
    damping: object,
    *,
    break_rule: str = "jkr",
    xtol: float = 1e-8,
) -> np.ndarray | float:
    """Critical sticking velocity v_c [m/s]: identical spheres stick head-on iff v_cn < v_c.

    B ∝ 1/v_cn (seed Eq. 19), so v_c = B(v) v / B_c(α) exactly, with B_c from
    :func:`critical_collision_parameter` (the root finding). Arguments as in
    :func:`head_on_impacts`.
    """
    b1, _, _ = _pair_scales(1.0, radius, density, youngs_modulus, poisson_ratio, surface_energy)
    al = _finite_array("damping", damping, allow_zero=True)
    b1, al = np.broadcast_arrays(b1, al)
    bc = np.asarray(critical_collision_parameter(al, break_rule=break_rule, xtol=xtol))
    vc = b1 / bc
    return float(vc) if vc.ndim == 0 else vc


def critical_velocity(
    particles: Particles, *, damping: float | None = None, break_rule: str = "jkr"
) -> float:
    """v_c [m/s] for a :class:`~smolagg.params.Particles` (α = ``particles.damping`` unless
    ``damping`` is given). See :func:`critical_velocity_from_properties`."""
    if not isinstance(particles, Particles):
        raise ValueError("particles must be a smolagg.params.Particles")
    if particles.surface_energy <= 0.0:
        raise ValueError("particles.surface_energy must be > 0 for a critical velocity")
    alpha = particles.damping if damping is None else non_negative("damping", damping)
    return float(
        critical_velocity_from_properties(
            particles.radius,
            particles.density,
            particles.youngs_modulus,
            particles.poisson_ratio,
            particles.surface_energy,
            alpha,
            break_rule=break_rule,
        )
    )


# --------------------------------------------------------------------------------------------
# Plain-Python / scipy reference (independent integrator, for tests and the benchmark)
def head_on_reference(
    collision_parameter: float,
    damping: float = 0.0,
    *,
    break_rule: str = "jkr",
    rtol: float = 1e-11,
) -> dict[str, float | bool]:
    """One collision of seed Eq. (18) with :func:`scipy.integrate.solve_ivp` (DOP853, events).

    A plain reference for the compiled kernel: the same physics (stable branch, contact from
    δ̂ = 0, break at δ̂_b, capture once the energy is below U(δ̂_b)), an independent integrator.
    Returns a dict with ``stuck``, ``restitution``, ``contact_duration``, ``max_overlap``,
    ``viscous_loss``, ``adhesive_loss``.
    """
    from scipy.integrate import solve_ivp

    rule = choice("break_rule", break_rule, BREAK_RULES)
    b = positive("collision_parameter", collision_parameter)
    alpha = non_negative("damping", damping)
    a_break = BREAK_RULES[rule]
    d_break = jkr.overlap_ratio(a_break)
    kb2 = _K * b * b
    u_break = 0.25 * kb2 * jkr.hysteresis_loss_ratio(a_break)

    def a_of(d: float) -> float:
        return jkr.contact_radius_ratio(max(d, -1.0))

    def rhs(_t, y):
        a = a_of(y[0])
        damp = b * alpha * math.sqrt(a)
        return [y[1], -damp * y[1] - kb2 * (a**3 - a**1.5), damp * y[1] ** 2]

    def ev_break(_t, y):
        return y[0] - d_break

    ev_break.terminal = True
    ev_break.direction = -1

    def ev_peak(_t, y):
        return y[1]

    ev_peak.terminal = True
    ev_peak.direction = -1

    def ev_capture(_t, y):
        return 0.5 * y[1] ** 2 + 0.25 * kb2 * jkr.elastic_energy_ratio(a_of(y[0])) - u_break

    ev_capture.terminal = True
    ev_capture.direction = -1

    y = np.array([0.0, 1.0, 0.0])
    t = 0.0
    span = 50.0 / (1.0 + b) + 20.0 * b ** (-0.8)
    peak_passed = False
    stuck = ev_capture(0.0, y) < 0.0
    d_max = 0.0
    for _ in range(1000):
        events = [ev_break]
        if not peak_passed:
            events.append(ev_peak)
        if not stuck:
            events.append(ev_capture)
        sol = solve_ivp(
            rhs, (t, t + span), y, method="DOP853", rtol=rtol, atol=1e-3 * rtol, events=events
        )
        d_max = max(d_max, float(np.max(sol.y[0])))
        names = [e.__name__ for e in events]
        hit = [
            (sol.t_events[i][0], names[i], sol.y_events[i][0])
            for i in range(len(events))
            if sol.t_events[i].size
        ]
        if not hit:
            t, y = float(sol.t[-1]), sol.y[:, -1]
            if stuck and (peak_passed or 0.5 * y[1] ** 2 < 1e-14):
                break
            continue
        te, name, ye = min(hit)
        t, y = float(te), np.array(ye)
        if name == "ev_break":
            e = abs(y[1])
            return {
                "stuck": False,
                "restitution": e,
                "contact_duration": t,
                "max_overlap": d_max,
                "viscous_loss": 2.0 * y[2],
                "adhesive_loss": 2.0 * u_break,
            }
        if name == "ev_peak":
            peak_passed = True
            d_max = max(d_max, float(y[0]))
            y[1] = min(y[1], 0.0)
        if name == "ev_capture":
            stuck = True
        if stuck and peak_passed:
            break
    return {
        "stuck": True,
        "restitution": 0.0,
        "contact_duration": math.inf,
        "max_overlap": d_max,
        "viscous_loss": 2.0 * y[2],
        "adhesive_loss": 1.0 - 2.0 * y[2],
    }
