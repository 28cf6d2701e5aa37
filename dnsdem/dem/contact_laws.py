"""The compiled pair law: one function per contact sub-model, called in a fixed order.

:func:`pair_interaction` evaluates, for one pair and one step, in the order of LAMMPS's granular
model (normal, damping, tangential, rolling, twisting), with lubrication first because it also
acts out of contact:

1. :func:`contact_state`: the hysteresis of the contact (forms at δ ≥ 0, breaks at δ < −δ_C for
   JKR, at δ < 0 for Hertz and ghosts) and the event;
2. :func:`lubrication` (seed Eq. 10);
3. :func:`normal_jkr` (seed Eqs. 6a, 7) or :func:`normal_hertz`;
4. :func:`normal_damping` (η_N of seed Eq. 6a);
5. :func:`sliding` (seed Eqs. 6b, 8a);
6. :func:`rolling` (seed Eqs. 6d, 8c);
7. :func:`twisting` (seed Eqs. 6c, 8b).

Each sub-model owns a slice of the pair's history row (``dnsdem.dem.state.H_*``): the JKR
inversion its warm start ``H_S_HAT``, sliding the spring ``H_XI_S`` (3), twisting the angle
``H_THETA_T``, rolling the spring ``H_XI_R`` (3); the contact state the start time ``H_T_START``
and v_cn ``H_VCN``. The coefficients come packed by :meth:`dnsdem.dem.contact.ContactModel.pack`
(``PRM_*``). The model is written out in ``docs/dem-models.md`` (contact mechanics).

Conventions (pair i < j): n = (x_j − x_i)/|x_j − x_i|, δ = 2r_p − |x_j − x_i|, v_ij = v_i − v_j,
δ̇ = v_ij·n; the force on i is returned, the force on j is its opposite.
"""

from __future__ import annotations

import math

import numba

from dnsdem.dem.contact import (
    KIND_ELASTIC,
    KIND_GHOST,
    KIND_JKR,
    KIND_STICK,
    PRM_A0,
    PRM_ALPHA,
    PRM_DC,
    PRM_EIJ,
    PRM_ETA_T_RATIO,
    PRM_FC,
    PRM_GIJ,
    PRM_H_CUT,
    PRM_H_MIN,
    PRM_KT_FACTOR,
    PRM_LIMIT_F,
    PRM_LIMIT_T,
    PRM_LUB_IN_CONTACT,
    PRM_LUB_MU,
    PRM_MIJ,
    PRM_MU,
    PRM_R,
    PRM_RADIUS,
    PRM_ROLL_DAMP,
    PRM_THETA,
    PRM_TWIST_ARM,
)
from dnsdem.dem.events import EVENT_BROKEN, EVENT_FORMED, EVENT_NONE
from dnsdem.dem.state import H_MECHANICS, H_S_HAT, H_T_START, H_THETA_T, H_VCN, H_XI_R, H_XI_S
from smolagg import jkr
from smolagg._jit import JIT, LOOP

__all__ = [
    "contact_state",
    "jkr_at",
    "lubrication",
    "normal_damping",
    "normal_hertz",
    "normal_jkr",
    "open_contact",
    "pair_interaction",
    "rolling",
    "rolling_stiffness",
    "sliding",
    "sliding_stiffness",
    "spring_loads",
    "twisting",
]

# The JKR laws, compiled from smolagg (not rewritten).
_jkr_sqrt_a_hat = numba.njit(jkr.contact_radius_ratio_sqrt_warm, **JIT)
_jkr_force = numba.njit(jkr.normal_elastic_force, **JIT)
_jkr_damping = numba.njit(jkr.normal_damping_coefficient, **JIT)
#: s = â^{1/2} at first touch, the warm start of a new contact.
S_TOUCH = math.sqrt(jkr.A_HAT_TOUCH)


@numba.extending.register_jitable(**LOOP)
def _tangent_rotate(h, k, c, nx, ny, nz):
    # Rotate the spring h[k, c:c+3] into the plane ⟂ n, keeping its magnitude.
    sx, sy, sz = h[k, c], h[k, c + 1], h[k, c + 2]
    mag = math.sqrt(sx * sx + sy * sy + sz * sz)
    if mag == 0.0:
        return
    dn = sx * nx + sy * ny + sz * nz
    tx, ty, tz = sx - dn * nx, sy - dn * ny, sz - dn * nz
    tm = math.sqrt(tx * tx + ty * ty + tz * tz)
    if tm == 0.0:
        h[k, c], h[k, c + 1], h[k, c + 2] = 0.0, 0.0, 0.0
        return
    f = mag / tm
    h[k, c], h[k, c + 1], h[k, c + 2] = tx * f, ty * f, tz * f


@numba.extending.register_jitable(**LOOP)
def open_contact(contact, hist, k, t, normal_velocity):
    """Mark pair row k in contact from time t [T0] with v_cn [U0]: the sub-models' history
    slots are reset and the contact's start time and v_cn recorded."""
    contact[k] = 1
    for c in range(H_MECHANICS):
        hist[k, c] = 0.0
    hist[k, H_T_START] = t
    hist[k, H_VCN] = normal_velocity


@numba.extending.register_jitable(**LOOP)
def _add_torques(torque, i, j, tx, ty, tz, sign_j):
    # τ on i, sign_j·τ on j
    torque[i, 0] += tx
    torque[i, 1] += ty
    torque[i, 2] += tz
    if sign_j > 0.0:
        torque[j, 0] += tx
        torque[j, 1] += ty
        torque[j, 2] += tz
    else:
        torque[j, 0] -= tx
        torque[j, 1] -= ty
        torque[j, 2] -= tz


@numba.extending.register_jitable(**LOOP)
def contact_state(kind, p, contact, hist, k, delta, ddot, t):
    """Contact hysteresis of pair row k at overlap δ [L0] and approach rate δ̇ [U0], time t.

    A pair out of contact forms one at δ ≥ 0: its mechanics slots are reset, the JKR warm start
    set to first touch, and t and v_cn = δ̇ stored. A contact breaks at δ < −δ_C (JKR), δ < 0
    (Hertz, ghosts); never for ``"hit-and-stick"``. Returns (in contact, ``EVENT_*``).
    """
    in_c = contact[k] != 0
    if not in_c:
        if delta >= 0.0:
            open_contact(contact, hist, k, t, ddot)
            hist[k, H_S_HAT] = S_TOUCH
            return True, EVENT_FORMED
        return False, EVENT_NONE
    if kind == KIND_JKR:
        if delta < -p[PRM_DC]:
            in_c = False
    elif kind == KIND_ELASTIC or kind == KIND_GHOST:
        if delta < 0.0:
            in_c = False
    if not in_c:
        contact[k] = 0
        return False, EVENT_BROKEN
    return True, EVENT_NONE


@numba.extending.register_jitable(**LOOP)
def lubrication(p, in_c, delta, ddot):
    """Squeeze-film force F_l = −(6πμR²/h) δ̇ along n on i (seed Eq. 10 with R = r_p/2), for
    gaps h = −δ below h_cut, h clamped to h ≥ h_min; during contact (only if enabled there)
    h = h_min. Returns (F_l [M0 L0/T0²], acts)."""
    gap = -delta
    if (in_c and p[PRM_LUB_IN_CONTACT] > 0.0) or (not in_c and gap < p[PRM_H_CUT]):
        h = p[PRM_H_MIN] if in_c else max(gap, p[PRM_H_MIN])
        rr = p[PRM_R]
        return -6.0 * math.pi * p[PRM_LUB_MU] * rr * rr / h * ddot, True
    return 0.0, False


@numba.extending.register_jitable(**LOOP)
def jkr_at(p, delta, s_guess):
    """The JKR elastic force P = 4F_C(â³ − â^{3/2}) (seed Eq. 6a) at overlap δ [L0], â from
    δ/δ_C by seed Eq. (7) warm-started from s_guess = â^{1/2}. δ/δ_C is held at −1 (the end of
    the stable branch) below it: only the never-breaking ``"hit-and-stick"`` bond gets there.
    Returns (P [M0 L0/T0²], a [L0], â [-], â^{1/2})."""
    x = delta / p[PRM_DC]
    if x < -1.0:
        x = -1.0
    s = _jkr_sqrt_a_hat(x, s_guess)
    a_hat = s * s
    a = a_hat * p[PRM_A0]
    return _jkr_force(a_hat, p[PRM_FC]), a, a_hat, s


@numba.extending.register_jitable(**LOOP)
def normal_jkr(p, hist, k, delta):
    """:func:`jkr_at` warm-started from ``hist[k, H_S_HAT]``, which it updates.
    Returns (P [M0 L0/T0²], a [L0], â [-])."""
    pn, a, a_hat, s = jkr_at(p, delta, hist[k, H_S_HAT])
    hist[k, H_S_HAT] = s
    return pn, a, a_hat


@numba.extending.register_jitable(**LOOP)
def normal_hertz(p, delta):
    """Hertz force P = 4E_ij a³/(3R) with a = (Rδ)^{1/2}. Returns (P, a [L0], â = 0)."""
    rr = p[PRM_R]
    a = math.sqrt(rr * max(delta, 0.0))
    return 4.0 * p[PRM_EIJ] * a * a * a / (3.0 * rr), a, 0.0


@numba.extending.register_jitable(**LOOP)
def normal_damping(p, a):
    """η_N = 2α(m_ij a E_ij/3)^{1/2} [M0/T0] (seed Eq. 6a text) at contact radius a [L0]."""
    return _jkr_damping(p[PRM_ALPHA], p[PRM_MIJ], a, p[PRM_EIJ])


@numba.extending.register_jitable(**LOOP)
def sliding_stiffness(p, a):
    """k_T = factor·G_ij a [M0/T0²] of the sliding spring (seed Eq. 6b) at contact radius a."""
    return p[PRM_KT_FACTOR] * p[PRM_GIJ] * a


@numba.extending.register_jitable(**LOOP)
def rolling_stiffness(p, a_hat):
    """k_R = 4F_C â^{3/2} [M0 L0/T0²] of the rolling spring (seed Eq. 6d) at â [-]."""
    return 4.0 * p[PRM_FC] * a_hat * math.sqrt(a_hat)


@numba.extending.register_jitable(**LOOP)
def sliding(p, hist, k, sticky, a, pn, eta_n, vx, vy, vz, ddot, nx, ny, nz, w, i, j, dt):
    """Sliding spring–dashpot–slider (seed Eq. 6b) on the spring ``hist[k, H_XI_S:+3]``.

    Sliding velocity v_s = v_ij − δ̇n + r_p(Ω_i + Ω_j) × n; the spring is rotated into the
    tangent plane, integrated, and the trial force F* = −k_T ξ − η_T v_s (k_T = factor·G_ij a,
    η_T = ratio·η_N) is capped at F_crit = μ_f|P + 2F_C| (seed Eq. 8a) with the spring reset to
    hold exactly the capped force (none for ``sticky`` bonds).
    Returns (F_t on i (3), F_crit, k_T, η_T).
    """
    fc = p[PRM_FC]
    rp = p[PRM_RADIUS]
    f_crit = p[PRM_MU] * abs(pn + 2.0 * fc) * p[PRM_LIMIT_F]
    kt = sliding_stiffness(p, a)
    eta_t = p[PRM_ETA_T_RATIO] * eta_n
    wsx = rp * (w[i, 0] + w[j, 0])
    wsy = rp * (w[i, 1] + w[j, 1])
    wsz = rp * (w[i, 2] + w[j, 2])
    vsx = vx - ddot * nx + (wsy * nz - wsz * ny)
    vsy = vy - ddot * ny + (wsz * nx - wsx * nz)
    vsz = vz - ddot * nz + (wsx * ny - wsy * nx)
    s = H_XI_S
    _tangent_rotate(hist, k, s, nx, ny, nz)
    hist[k, s] += vsx * dt
    hist[k, s + 1] += vsy * dt
    hist[k, s + 2] += vsz * dt
    ftx = -kt * hist[k, s] - eta_t * vsx
    fty = -kt * hist[k, s + 1] - eta_t * vsy
    ftz = -kt * hist[k, s + 2] - eta_t * vsz
    ft = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
    if not sticky and ft > f_crit:
        if ft > 0.0:
            sc = f_crit / ft
            ftx, fty, ftz = ftx * sc, fty * sc, ftz * sc
        if kt > 0.0:
            hist[k, s] = -(ftx + eta_t * vsx) / kt
            hist[k, s + 1] = -(fty + eta_t * vsy) / kt
            hist[k, s + 2] = -(ftz + eta_t * vsz) / kt
    return ftx, fty, ftz, f_crit, kt, eta_t


@numba.extending.register_jitable(**LOOP)
def rolling(p, hist, k, sticky, a_hat, nx, ny, nz, w, i, j, dt):
    """Rolling spring–dashpot–slider (seed Eq. 6d) on the spring ``hist[k, H_XI_R:+3]``.

    v_L = −R(Ω_i − Ω_j) × n; the moment vector Q* = k_R ξ_R + η_R v_L with k_R = 4F_C â^{3/2} and
    η_R = αR(m_ij k_R/R)^{1/2} (or 0) is capped at M_crit = k_R θ_crit R (seed Eq. 8c) with the
    spring reset (none for ``sticky`` bonds). Without adhesion (F_C = 0) there is no rolling
    resistance. Returns (τ_i = n × Q (3), acts); τ_j = −τ_i.
    """
    fc = p[PRM_FC]
    if not (fc > 0.0):
        return 0.0, 0.0, 0.0, False
    rr = p[PRM_R]
    kr = rolling_stiffness(p, a_hat)
    mr_crit = kr * p[PRM_THETA] * rr * p[PRM_LIMIT_F]
    eta_r = 0.0
    if p[PRM_ROLL_DAMP] > 0.0:
        eta_r = p[PRM_ALPHA] * rr * math.sqrt(p[PRM_MIJ] * kr / rr)
    drx = w[i, 0] - w[j, 0]
    dry = w[i, 1] - w[j, 1]
    drz = w[i, 2] - w[j, 2]
    vlx = -rr * (dry * nz - drz * ny)
    vly = -rr * (drz * nx - drx * nz)
    vlz = -rr * (drx * ny - dry * nx)
    s = H_XI_R
    _tangent_rotate(hist, k, s, nx, ny, nz)
    hist[k, s] += vlx * dt
    hist[k, s + 1] += vly * dt
    hist[k, s + 2] += vlz * dt
    qx = kr * hist[k, s] + eta_r * vlx
    qy = kr * hist[k, s + 1] + eta_r * vly
    qz = kr * hist[k, s + 2] + eta_r * vlz
    qm = math.sqrt(qx * qx + qy * qy + qz * qz)
    if not sticky and qm > mr_crit:
        sc = mr_crit / qm
        qx, qy, qz = qx * sc, qy * sc, qz * sc
        hist[k, s] = (qx - eta_r * vlx) / kr
        hist[k, s + 1] = (qy - eta_r * vly) / kr
        hist[k, s + 2] = (qz - eta_r * vlz) / kr
    return ny * qz - nz * qy, nz * qx - nx * qz, nx * qy - ny * qx, True


@numba.extending.register_jitable(**LOOP)
def twisting(p, hist, k, sticky, a, f_crit, kt, eta_t, nx, ny, nz, w, i, j, dt):
    """Twisting spring–dashpot–slider (seed Eq. 6c) on the angle ``hist[k, H_THETA_T]``.

    Ω_T = (Ω_i − Ω_j)·n; trial M* = −(k_T a²/2)θ_T − (η_T a²/2)Ω_T, capped at
    M_crit = arm·a·F_crit (seed Eq. 8b, arm 3π/16) with the angle reset (none for ``sticky``
    bonds). Returns M; the torque is M n on i and −M n on j.
    """
    om_t = (w[i, 0] - w[j, 0]) * nx + (w[i, 1] - w[j, 1]) * ny + (w[i, 2] - w[j, 2]) * nz
    hist[k, H_THETA_T] += om_t * dt
    k_tw = 0.5 * kt * a * a
    eta_tw = 0.5 * eta_t * a * a
    mt = -k_tw * hist[k, H_THETA_T] - eta_tw * om_t
    m_crit = p[PRM_TWIST_ARM] * a * f_crit * p[PRM_LIMIT_T] / p[PRM_LIMIT_F]
    if not sticky and abs(mt) > m_crit:
        mt = m_crit if mt > 0.0 else -m_crit
        if k_tw > 0.0:
            hist[k, H_THETA_T] = -(mt + eta_tw * om_t) / k_tw
    return mt


@numba.extending.register_jitable(**LOOP)
def spring_loads(kind, p, hist, k, dx, dy, dz, out):
    """The elastic loads of the bonded pair k = (i, j) at its stored state, without a step and
    without changing its history: the normal force (JKR or Hertz at δ = 2r_p − |x_j − x_i|,
    the JKR root from the warm start of ``hist[k, H_S_HAT]``, not stored) and the sliding,
    rolling and twisting springs as stored (within their slip limits, where the pair law
    leaves them; no dashpots: they vanish under rigid motion).
    ``dx, dy, dz``: minimum-image x_j − x_i [L0]. Writes ``out`` (9,): the force on i (the
    force on j is its opposite), the torque on i, the torque on j."""
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    nx, ny, nz = dx / r, dy / r, dz / r
    delta = 2.0 * p[PRM_RADIUS] - r
    if kind == KIND_ELASTIC:
        pn, a, a_hat = normal_hertz(p, delta)
        kr = 0.0
    else:
        pn, a, a_hat, _s = jkr_at(p, delta, hist[k, H_S_HAT])
        kr = rolling_stiffness(p, a_hat) if p[PRM_FC] > 0.0 else 0.0
    kt = sliding_stiffness(p, a)
    c = H_XI_S
    ftx, fty, ftz = -kt * hist[k, c], -kt * hist[k, c + 1], -kt * hist[k, c + 2]
    out[0] = -pn * nx + ftx
    out[1] = -pn * ny + fty
    out[2] = -pn * nz + ftz
    rp = p[PRM_RADIUS]
    c = H_XI_R
    qx, qy, qz = kr * hist[k, c], kr * hist[k, c + 1], kr * hist[k, c + 2]
    mt = -0.5 * kt * a * a * hist[k, H_THETA_T]
    # sliding r_p n × F_t on both; rolling ±n × Q; twisting ±M n
    sx, sy, sz = rp * (ny * ftz - nz * fty), rp * (nz * ftx - nx * ftz), rp * (nx * fty - ny * ftx)
    rx, ry, rz = ny * qz - nz * qy, nz * qx - nx * qz, nx * qy - ny * qx
    out[3] = sx + rx + mt * nx
    out[4] = sy + ry + mt * ny
    out[5] = sz + rz + mt * nz
    out[6] = sx - rx - mt * nx
    out[7] = sy - ry - mt * ny
    out[8] = sz - rz - mt * nz


@numba.extending.register_jitable(**LOOP)
def pair_interaction(kind, lub, p, i, j, dx, dy, dz, v, w, contact, hist, k, dt, t, force, torque):
    """Forces and torques of pair k = (i, j) for one step; updates its history.

    ``kind`` (a ``KINDS`` code) and ``lub`` (bool) are compile-time constants in the specialised
    kernels. The sub-models run in the order of the module docstring; the torques are added
    sliding, twisting, rolling.

    Parameters
    ----------
    p : packed coefficients (:meth:`ContactModel.pack`); i, j : particle indices (i < j);
    dx, dy, dz : minimum-image x_j − x_i [L0]; v, w : velocities and angular velocities (n, 3);
    contact : int8 (m,) contact flags; hist : (m, HIST_SIZE) histories (``state.H_*``);
    k : row of the pair; dt : step [T0]; t : time at the start of the step [T0];
    force, torque : (n, 3) accumulators (added to).

    Returns
    -------
    int : ``EVENT_NONE``, ``EVENT_FORMED`` (the contact formed in this step; v_cn is stored
    in ``hist[k, H_VCN]`` and the start time in ``hist[k, H_T_START]``) or ``EVENT_BROKEN``.
    """
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if r > 0.0:
        nx, ny, nz = dx / r, dy / r, dz / r
    else:  # coincident centres (ghosts passing through each other): any direction
        nx, ny, nz = 1.0, 0.0, 0.0
    delta = 2.0 * p[PRM_RADIUS] - r
    vx = v[i, 0] - v[j, 0]
    vy = v[i, 1] - v[j, 1]
    vz = v[i, 2] - v[j, 2]
    ddot = vx * nx + vy * ny + vz * nz
    in_c, event = contact_state(kind, p, contact, hist, k, delta, ddot, t)
    fnx, fny, fnz = 0.0, 0.0, 0.0
    if lub and kind != KIND_GHOST:
        fl, acts = lubrication(p, in_c, delta, ddot)
        if acts:
            fnx += fl * nx
            fny += fl * ny
            fnz += fl * nz
    if in_c and kind != KIND_GHOST:
        sticky = kind == KIND_STICK
        if kind == KIND_ELASTIC:
            pn, a, a_hat = normal_hertz(p, delta)
        else:
            pn, a, a_hat = normal_jkr(p, hist, k, delta)
        eta_n = normal_damping(p, a)
        fn = pn + eta_n * ddot
        fnx -= fn * nx
        fny -= fn * ny
        fnz -= fn * nz
        ftx, fty, ftz, f_crit, kt, eta_t = sliding(
            p, hist, k, sticky, a, pn, eta_n, vx, vy, vz, ddot, nx, ny, nz, w, i, j, dt
        )
        rx, ry, rz, rolls = rolling(p, hist, k, sticky, a_hat, nx, ny, nz, w, i, j, dt)
        mt = twisting(p, hist, k, sticky, a, f_crit, kt, eta_t, nx, ny, nz, w, i, j, dt)
        fnx += ftx
        fny += fty
        fnz += ftz
        # sliding: τ_i = τ_j = r_p n × F_t
        rp = p[PRM_RADIUS]
        tqx = rp * (ny * ftz - nz * fty)
        tqy = rp * (nz * ftx - nx * ftz)
        tqz = rp * (nx * fty - ny * ftx)
        _add_torques(torque, i, j, tqx, tqy, tqz, 1.0)
        _add_torques(torque, i, j, mt * nx, mt * ny, mt * nz, -1.0)
        if rolls:
            _add_torques(torque, i, j, rx, ry, rz, -1.0)
    force[i, 0] += fnx
    force[i, 1] += fny
    force[i, 2] += fnz
    force[j, 0] -= fnx
    force[j, 1] -= fny
    force[j, 2] -= fnz
    return event
