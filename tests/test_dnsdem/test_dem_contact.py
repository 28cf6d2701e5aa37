"""Contact sub-models: head-on JKR collisions against smolagg.collision, energy conservation,
slider limits, hysteresis, lubrication, reduced stiffness, coefficient validation."""

import math

import numpy as np
import pytest

from dnsdem.dem import contact as C
from dnsdem.dem import contact_laws as L
from dnsdem.dem import events as E
from dnsdem.dem import state
from dnsdem.dem.two_body import simulate_pair
from smolagg import collision, jkr
from smolagg.params import Scene

RP = 0.01
E_STAR = 1.0e6  # 100 MPa in paper units


def _model(alpha=0.2, gamma=1.0, kind="jkr", lam=1.0, friction=0.3, lub=False, **kw):
    return C.ContactModel(
        kind=kind,
        radius=RP,
        density=80.0,
        normal=C.NormalElastic(E_STAR, 0.3, gamma),
        damping=C.NormalDamping(alpha),
        sliding=C.Sliding(friction=friction),
        lubrication=C.Lubrication(enabled=lub),
        stiffness_scale=lam,
        **kw,
    )


def _with_b(b, alpha, v=0.2, lam=1.0):
    # γ such that B(v) = b (B ∝ γ^{5/6} at fixed E, and λ leaves B unchanged)
    b1 = _model(alpha, 1.0).collision_parameter(v)
    return _model(alpha, (b / b1) ** 1.2, lam=lam)


def _head_on(m, v, steps_per_tc=2000, offset=0.0):
    x = np.array([[0.0, 0.0, 0.0], [2 * RP + 1e-9, offset, 0.0]])
    x[1] *= (2 * RP + 1e-9) / np.linalg.norm(x[1])
    vel = np.array([[v / 2, 0.0, 0.0], [-v / 2, 0.0, 0.0]])
    dt = m.contact_time(v) / steps_per_tc
    r = simulate_pair(m, x, vel, dt=dt, n_steps=40 * steps_per_tc)
    return r, (r.velocity[1, 0] - r.velocity[0, 0]) / v


CASES = [(b, a) for a in (0.0, 0.1, 0.3) for b in (0.05, 0.15, 0.35, 0.6, 1.0)]


@pytest.mark.parametrize(("b", "alpha"), CASES)
def test_head_on_matches_smolagg_collision(b, alpha):
    m = _with_b(b, alpha)
    assert abs(m.collision_parameter(0.2) / b - 1.0) < 1e-12
    r, e = _head_on(m, 0.2)
    ref = collision.head_on(b, alpha)
    assert r.in_contact == bool(ref.stuck)
    assert r.n_formed == 1 and abs(r.impact_velocity - 0.2) < 1e-12
    if ref.stuck:
        assert r.n_broken == 0
    else:
        assert r.n_broken == 1
        assert abs(e - float(ref.restitution)) < 0.01 * float(ref.restitution)


@pytest.mark.parametrize("b", [0.1, 0.4, 0.7])
def test_undamped_restitution_closed_form(b):
    _r, e = _head_on(_with_b(b, 0.0), 0.2)
    assert abs(e - math.sqrt(1.0 - (b / 0.7670) ** 2)) < 0.01


@pytest.mark.parametrize(("b", "alpha"), [(0.15, 0.1), (0.35, 0.3), (1.0, 0.1)])
def test_reduced_stiffness_keeps_head_on_outcome(b, alpha):
    full = _with_b(b, alpha)
    soft = _with_b(b, alpha, lam=1e-2)
    assert abs(soft.collision_parameter(0.2) / full.collision_parameter(0.2) - 1) < 1e-12
    assert soft.contact_time(0.2) > 5.0 * full.contact_time(0.2)  # cheaper: longer contact
    r_full, e_full = _head_on(full, 0.2)
    r_soft, e_soft = _head_on(soft, 0.2)
    assert r_full.in_contact == r_soft.in_contact
    if not r_full.in_contact:
        assert abs(e_soft - e_full) < 0.01 * e_full
    # the critical limits are restored: sliding force (∝F_C) and twisting torque (∝aF_C)
    pf, ps = full.pack(), soft.pack()
    assert abs(ps[C.PRM_FC] * ps[C.PRM_LIMIT_F] / pf[C.PRM_FC] - 1) < 1e-12
    twist_f = pf[C.PRM_A0] * pf[C.PRM_FC]
    twist_s = ps[C.PRM_A0] * ps[C.PRM_FC] * ps[C.PRM_LIMIT_T]
    assert abs(twist_s / twist_f - 1) < 1e-12


@pytest.mark.parametrize(("b", "alpha"), CASES)
def test_head_on_at_100_steps_per_contact(b, alpha):
    # the committed 128³ Ad = 64 run (λ = 1/32, dt_C = 6.25e-5) resolves a contact at
    # v_cn = 0.2 with 114 collision steps (≥ 76 up to v_max = 1.5): the outcome is that of
    # smolagg.collision and e is within 0.015 (within 1 % away from the critical B)
    m = _with_b(b, alpha, lam=1.0 / 32.0)
    ref = collision.head_on(b, alpha)
    r, e = _head_on(m, 0.2, steps_per_tc=100)
    assert r.in_contact == bool(ref.stuck)
    if not ref.stuck:
        assert abs(e - float(ref.restitution)) < 0.015


@pytest.mark.numba
def test_elastic_frictionless_collision_conserves_energy():
    m = _model(alpha=0.0, kind="elastic", friction=0.0)
    r, _e = _head_on(m, 0.3, offset=0.3 * RP)  # oblique impact
    v0 = np.array([[0.15, 0.0, 0.0], [-0.15, 0.0, 0.0]])
    ke0 = 0.5 * np.sum(v0**2)
    ke1 = 0.5 * np.sum(r.velocity**2)
    assert r.n_broken == 1
    assert abs(ke1 / ke0 - 1.0) < 1e-5
    assert np.allclose(r.velocity.sum(axis=0), 0.0, atol=1e-14)  # momentum
    assert np.all(r.angular_velocity == 0.0)


@pytest.mark.parametrize(("alpha", "e_hertz"), [(0.1, 0.869), (0.2, 0.754), (0.5, 0.486)])
def test_hertz_damping_restitution_table(alpha, e_hertz):
    # e(α) of the Hertz law with η_N = 2α(m_ij a E_ij/3)^{1/2} (docs/dem-models.md)
    _r, e = _head_on(_model(alpha=alpha, kind="elastic"), 0.2)
    assert abs(e - e_hertz) < 0.005


def _pair_at(overlap):
    x = np.array([[0.0, 0.0, 0.0], [2 * RP - overlap, 0.0, 0.0]])
    return x


def _call(m, x, v, w, contact, hist, dt=1e-6, t=0.0):
    f = np.zeros((2, 3))
    tq = np.zeros((2, 3))
    d = x[1] - x[0]
    ev = L.pair_interaction(
        m.kind_code, m.lubrication.enabled, m.pack(), 0, 1, d[0], d[1], d[2],
        v, w, contact, hist, 0, dt, t, f, tq,
    )  # fmt: skip
    return ev, f, tq


def _fresh():
    h = np.zeros((1, state.HIST_SIZE))
    return np.zeros(1, np.int8), h


def test_jkr_hysteresis_state_machine():
    m = _model(alpha=0.0)
    dc = m.critical_overlap
    fc = m.pull_off_force
    zero = np.zeros((2, 3))
    contact, hist = _fresh()
    ev, f, _ = _call(m, _pair_at(-0.5 * dc), zero, zero, contact, hist)
    assert ev == E.EVENT_NONE and contact[0] == 0 and np.all(f == 0)  # approach: no force
    ev, f, _ = _call(m, _pair_at(0.0), zero, zero, contact, hist)
    assert ev == E.EVENT_FORMED and contact[0] == 1
    assert abs(f[0, 0] / fc - 8.0 / 9.0) < 1e-12  # attraction toward j (+x): −P n, P = −8/9 F_C
    ev, f, _ = _call(m, _pair_at(-0.5 * dc), zero, zero, contact, hist)
    assert ev == E.EVENT_NONE and f[0, 0] > 0  # still attractive inside (−δ_C, 0)
    p_expected = jkr.jkr_normal_force(-0.5 * dc, dc, fc)
    assert abs(-f[0, 0] - p_expected) < 1e-12 * fc
    ev, f, _ = _call(m, _pair_at(-1.001 * dc), zero, zero, contact, hist)
    assert ev == E.EVENT_BROKEN and contact[0] == 0 and np.all(f == 0)
    # hit-and-stick never breaks
    ms = _model(alpha=0.0, kind="hit-and-stick")
    contact, hist = _fresh()
    _call(ms, _pair_at(0.0), zero, zero, contact, hist)
    ev, f, _ = _call(ms, _pair_at(-3.0 * dc), zero, zero, contact, hist)
    assert ev == E.EVENT_NONE and contact[0] == 1 and f[0, 0] > 0
    # ghost: overlap events, never a force
    mg = _model(alpha=0.2, kind="ghost", lub=True)
    contact, hist = _fresh()
    ev, f, tq = _call(mg, _pair_at(1e-4), np.array([[1.0, 0, 0], [0, 0, 0]]), zero, contact, hist)
    assert ev == E.EVENT_FORMED and np.all(f == 0) and np.all(tq == 0)
    assert hist[0, state.H_VCN] == 1.0


def _equilibrium(m):
    return _pair_at(jkr.OVERLAP_RATIO_EQUILIBRIUM * m.critical_overlap)


@pytest.mark.parametrize("mode", ["sliding", "rolling", "twisting"])
def test_slider_limits_saturate_and_oppose(mode):
    m = _model(alpha=0.2)
    fc = m.pull_off_force
    a0 = m.pack()[C.PRM_A0]
    x = _equilibrium(m)
    v = np.zeros((2, 3))
    w = np.zeros((2, 3))
    om = 2.0
    if mode == "sliding":
        v[0, 1] = 0.05  # i slides along +y
        limit = 0.3 * fc * 2.0  # μ_f F_C |4(â³ − â^{3/2}) + 2| at â = 1
    elif mode == "rolling":
        w[0, 2], w[1, 2] = om, -om  # no sliding: r(Ω_i + Ω_j) = 0
        limit = 4.0 * fc * 0.01 * m.reduced_radius  # 4 F_C â^{3/2} θ_crit R at â = 1
    else:
        w[0, 0], w[1, 0] = om, -om  # about n = +x
        limit = 3.0 * math.pi * a0 * (0.3 * fc * 2.0) / 16.0
    contact, hist = _fresh()
    _call(m, x, np.zeros((2, 3)), np.zeros((2, 3)), contact, hist)  # form the contact
    contact[0] = 1
    hist[0, state.H_S_HAT] = 1.0
    hist[0, : state.H_S_HAT] = 0.0
    mags = []
    for _ in range(4000):
        _, f, tq = _call(m, x, v, w, contact, hist, dt=1e-5)
        if mode == "sliding":
            mags.append(np.hypot(f[0, 1], f[0, 2]))
            assert f[0, 1] <= 0.0  # opposes the sliding of i
        elif mode == "rolling":
            mags.append(np.linalg.norm(tq[0]))
            assert tq[0, 2] <= 0.0 and tq[1, 2] >= 0.0  # opposes each rotation
        else:
            mags.append(abs(tq[0, 0]))
            assert tq[0, 0] <= 0.0 and tq[1, 0] >= 0.0
    mags = np.array(mags)
    assert np.max(mags) <= limit * (1 + 1e-9)
    assert abs(mags[-1] / limit - 1.0) < 1e-9  # saturated
    assert mags[5] < 0.5 * limit  # the spring builds up first
    # the spring was reset at the limit: releasing the motion leaves exactly the limit load
    _, f, tq = _call(m, x, np.zeros((2, 3)), np.zeros((2, 3)), contact, hist, dt=1e-5)
    held = {"sliding": np.hypot(f[0, 1], f[0, 2]), "rolling": np.linalg.norm(tq[0])}
    held["twisting"] = abs(tq[0, 0])
    assert held[mode] <= limit * (1 + 1e-9)


def test_lubrication_force_and_clamp():
    m = _model(kind="elastic", lub=True)
    mu, r_red = 1e-3, RP / 2
    zero = np.zeros((2, 3))
    v = np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])  # δ̇ = 0.1, approaching
    for gap, h_used in [(5e-5, 5e-5), (1e-7, 2e-6)]:
        contact, hist = _fresh()
        _, f, _ = _call(m, _pair_at(-gap), v, zero, contact, hist)
        assert abs(f[0, 0] + 6 * math.pi * mu * r_red**2 / h_used * 0.1) < 1e-14
        assert f[1, 0] == -f[0, 0]
    contact, hist = _fresh()
    _, f, _ = _call(m, _pair_at(-2e-4), v, zero, contact, hist)  # beyond h_cut = 1e-4
    assert np.all(f == 0)


def test_submodels_validate():
    with pytest.raises(ValueError, match="alpha"):
        C.NormalDamping(-0.1)
    with pytest.raises(ValueError, match="friction"):
        C.Sliding(friction=-1)
    with pytest.raises(ValueError, match="damping"):
        C.Rolling(damping="viscous")
    with pytest.raises(ValueError, match="arm"):
        C.Twisting(arm=0.0)
    with pytest.raises(ValueError, match="minimum_ratio"):
        C.Lubrication(cutoff_ratio=1e-4, minimum_ratio=1e-3)
    with pytest.raises(ValueError, match="poisson_ratio"):
        C.NormalElastic(1e6, 0.5)
    with pytest.raises(ValueError, match="surface_energy"):
        _model(gamma=0.0)
    with pytest.raises(ValueError, match="stiffness_scale"):
        _model(lam=2.0)
    with pytest.raises(ValueError, match="kind"):
        _model(kind="soft")


def test_from_scene_converts_to_paper_units():
    m = C.ContactModel.from_scene(Scene.paper(St_k=5.8, Ad=64))
    assert abs(m.radius - 0.01) < 1e-15 and abs(m.density - 80.0) < 1e-12
    assert abs(m.normal.youngs_modulus - 1e6) < 1e-6
    assert abs(m.normal.surface_energy - 64 * 80 * 0.28**2 * 0.01) < 1e-9  # γ* = Ad ρ_p u'² r_p
    assert abs(m.lubrication.viscosity - 1e-3) < 1e-15
    assert m.damping.alpha == 0.2 and m.sliding.friction == 0.3


def test_lubrication_during_contact_is_an_option():
    v = np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    zero = np.zeros((2, 3))
    forces = {}
    for in_contact in (False, True):
        m = C.ContactModel(
            kind="elastic", radius=RP, density=80.0, normal=C.NormalElastic(E_STAR, 0.3),
            damping=C.NormalDamping(0.0), lubrication=C.Lubrication(in_contact=in_contact),
        )  # fmt: skip
        contact, hist = _fresh()
        _, f, _ = _call(m, _pair_at(1e-5), v, zero, contact, hist)
        forces[in_contact] = f[0, 0]
    hertz = 4.0 * E_STAR / (2 * 0.91) * (RP / 2 * 1e-5) ** 1.5 / (3 * RP / 2)
    assert abs(forces[False] + hertz) < 1e-12 * hertz  # Hertz only
    lub = 6 * math.pi * 1e-3 * (RP / 2) ** 2 / (2e-4 * RP) * 0.1
    assert abs(forces[True] + hertz + lub) < 1e-12 * (hertz + lub)


@pytest.mark.parametrize(("in_contact", "sticks"), [(False, False), (True, True)])
def test_weakly_adhesive_head_on_with_lubrication(in_contact, sticks):
    # paper scene St_k = 5.8, Ad = 1.3 at v_cn = 0.3 (B = 0.059): rebounds unless the squeeze
    # film also damps the contact itself
    m = C.ContactModel.from_scene(Scene.paper(St_k=5.8, Ad=1.3),
                                  lubrication_in_contact=in_contact)  # fmt: skip
    x = np.array([[0.0, 0.0, 0.0], [2 * RP + 1e-3 * RP, 0.0, 0.0]])
    r = simulate_pair(m, x, np.array([[0.15, 0, 0], [-0.15, 0, 0]]), dt=6.25e-6, n_steps=20000)
    assert r.in_contact == sticks


# --- each sub-model of the pair law on its own (plain Python calls of the jitable laws) --------
def _row(s_hat=1.0):
    h = np.zeros((1, state.HIST_SIZE))
    h[0, state.H_S_HAT] = s_hat
    return h


def test_normal_submodels_at_the_jkr_special_points():
    m = _model(alpha=0.3)
    p, dc, fc = m.pack(), m.critical_overlap, m.pull_off_force
    for delta, a_hat, force in [
        (0.0, jkr.A_HAT_TOUCH, -8.0 / 9.0 * fc),
        (jkr.OVERLAP_RATIO_EQUILIBRIUM * dc, 1.0, 0.0),
        (-dc, jkr.A_HAT_BREAK, -5.0 / 9.0 * fc),
    ]:
        pn, a, ah = L.normal_jkr(p, _row(1.5), 0, delta)
        assert abs(ah - a_hat) < 1e-12 and abs(a - a_hat * p[C.PRM_A0]) < 1e-15
        assert abs(pn - force) < 1e-11 * fc
        eta = L.normal_damping(p, a)
        assert eta == jkr.normal_damping_coefficient(0.3, m.reduced_mass, a, m.effective_modulus)
    pe, ae, _ = L.normal_hertz(_model(kind="elastic").pack(), 1e-5)
    r_red, e_ij = RP / 2, E_STAR / (2 * 0.91)
    assert abs(ae - math.sqrt(r_red * 1e-5)) < 1e-18
    assert abs(pe - 4 * e_ij * ae**3 / (3 * r_red)) < 1e-12 * pe


def test_sliding_submodel_one_step_and_cap():
    m = _model(alpha=0.2)
    p, fc = m.pack(), m.pull_off_force
    a = p[C.PRM_A0]
    eta_n = L.normal_damping(p, a)
    kt = 8.0 * m.normal.effective_shear_modulus * a
    w = np.zeros((2, 3))
    h = _row()
    vs = 1e-3  # i slides along +y against j, normal along x
    f = L.sliding(p, h, 0, False, a, 0.0, eta_n, 0.0, vs, 0.0, 0.0, 1.0, 0.0, 0.0, w, 0, 1, 1e-5)
    # a fresh spring: F = −k_T v_s dt − η_T v_s, below F_crit = μ_f·2F_C at P = 0
    assert abs(f[1] + kt * vs * 1e-5 + eta_n * vs) < 1e-12 * abs(f[1])
    assert f[0] == 0.0 and f[2] == 0.0 and abs(f[3] - 0.3 * 2.0 * fc) < 1e-15
    assert abs(h[0, state.H_XI_S + 1] - vs * 1e-5) < 1e-20
    # far beyond the limit: the force is capped and the spring holds the capped force
    h = _row()
    f = L.sliding(p, h, 0, False, a, 0.0, eta_n, 0.0, 10.0, 0.0, 0.0, 1.0, 0.0, 0.0, w, 0, 1, 1e-2)
    assert abs(abs(f[1]) - f[3]) < 1e-12 * f[3]
    assert abs(-kt * h[0, state.H_XI_S + 1] - eta_n * 10.0 - f[1]) < 1e-9 * f[3]
    # a bond that never slips ("hit-and-stick") is not capped
    h = _row()
    f = L.sliding(p, h, 0, True, a, 0.0, eta_n, 0.0, 10.0, 0.0, 0.0, 1.0, 0.0, 0.0, w, 0, 1, 1e-2)
    assert abs(f[1]) > 10 * f[3]


def test_rolling_and_twisting_submodels_one_step():
    m = _model(alpha=0.2)
    p, fc, r_red = m.pack(), m.pull_off_force, m.reduced_radius
    a = p[C.PRM_A0]
    w = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, -2.0]])  # counter-rotation about z, n = +x
    dt = 1e-6
    tx, ty, tz, acts = L.rolling(p, _row(), 0, False, 1.0, 1.0, 0.0, 0.0, w, 0, 1, dt)
    kr = 4.0 * fc
    eta_r = 0.2 * r_red * math.sqrt(m.reduced_mass * kr / r_red)
    v_l = -r_red * 4.0  # v_L = −R(Ω_i − Ω_j) × n, its y component
    assert acts and tx == 0.0 and ty == 0.0
    assert abs(tz - (kr * v_l * dt + eta_r * v_l)) < 1e-12 * abs(tz)  # τ_i = n × Q
    assert tz < 0.0  # opposes Ω_i
    assert (
        L.rolling(_model(kind="elastic").pack(), _row(), 0, False, 1.0, 1, 0, 0, w, 0, 1, dt)[3]
        is False
    )  # no adhesion: no rolling resistance
    w = np.array([[3.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # twist about n = +x
    eta_n = L.normal_damping(p, a)
    kt = 8.0 * m.normal.effective_shear_modulus * a
    h = _row()
    mt = L.twisting(p, h, 0, False, a, 1.0, kt, eta_n, 1.0, 0.0, 0.0, w, 0, 1, dt)
    assert abs(h[0, state.H_THETA_T] - 3.0 * dt) < 1e-20
    assert abs(mt + 0.5 * kt * a * a * 3.0 * dt + 0.5 * eta_n * a * a * 3.0) < 1e-12 * abs(mt)
    cap = L.twisting(p, _row(), 0, False, a, 1e-12, kt, eta_n, 1.0, 0.0, 0.0, w, 0, 1, dt)
    assert abs(cap + 3.0 * math.pi / 16.0 * a * 1e-12) < 1e-24  # M_crit = (3π/16) a F_crit


def test_lubrication_submodel_and_contact_state():
    m = _model(kind="jkr", lub=True)
    p = m.pack()
    fl, acts = L.lubrication(p, False, -5e-5, 0.1)
    assert acts and abs(fl + 6 * math.pi * 1e-3 * (RP / 2) ** 2 / 5e-5 * 0.1) < 1e-15
    assert L.lubrication(p, False, -2e-4, 0.1) == (0.0, False)  # beyond h_cut
    assert L.lubrication(p, True, 1e-5, 0.1) == (0.0, False)  # not during contact by default
    contact, hist = _fresh()
    assert L.contact_state(C.KIND_JKR, p, contact, hist, 0, -1e-6, 0.2, 0.5) == (
        False,
        E.EVENT_NONE,
    )
    assert L.contact_state(C.KIND_JKR, p, contact, hist, 0, 0.0, 0.2, 0.5) == (True, E.EVENT_FORMED)
    assert hist[0, state.H_T_START] == 0.5 and hist[0, state.H_VCN] == 0.2
    assert hist[0, state.H_S_HAT] == L.S_TOUCH
    dc = m.critical_overlap
    assert L.contact_state(C.KIND_JKR, p, contact, hist, 0, -0.99 * dc, 0.0, 0.6)[1] == 0
    assert L.contact_state(C.KIND_JKR, p, contact, hist, 0, -1.01 * dc, 0.0, 0.7) == (
        False,
        E.EVENT_BROKEN,
    )
