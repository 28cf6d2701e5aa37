"""Settled agglomerates of soft contacts crossing a fluid step as rigid bodies: the deviation
from rigid motion against numpy, a settled JKR doublet in one rigid step against its contact
laws, the three conditions that keep an agglomerate soft, and the thread independence."""

import math

import numba
import numpy as np
import pytest

from dnsdem.config import preset
from dnsdem.dem import contact as C
from dnsdem.dem import integrator as I
from dnsdem.dem import rigid as R
from dnsdem.dem import settled as ST
from dnsdem.dem import state as S
from dnsdem.dem.fluid_forces import FluidForceModel

RP = 0.01
BOX = 2 * math.pi
MODEL = C.ContactModel(
    kind="jkr",
    radius=RP,
    density=80.0,
    normal=C.NormalElastic(1e6, 0.3, 1.0),
    damping=C.NormalDamping(0.2),
    lubrication=C.Lubrication(enabled=False),
    stiffness_scale=1 / 32,
)
FLUID = FluidForceModel(volume_fraction=0.0, saffman=False, magnus=False)

_deviation = numba.njit(ST.rigid_deviation)
_moments = numba.njit(R.body_moments)
_soft_step = numba.njit(ST.is_soft_step)


def _integrator(mode="rigid", **kw):
    kw.setdefault("interpolate_every", 20)
    return I.DEMIntegrator(MODEL, FLUID, box=BOX, dt_collision=6.25e-5,
                           isolated_flight="exact", settled_agglomerates=mode, **kw)  # fmt: skip


def _deviation_of(p, idx):
    rel = np.zeros((p.n, 3))
    b = np.zeros(R.N_BODY)
    _moments(idx, p.position, p.velocity, p.angular_velocity, MODEL.mass,
             MODEL.moment_of_inertia, BOX, rel, b)  # fmt: skip
    return _deviation(idx, rel, b, p.velocity, p.angular_velocity, RP)


def _steps(integ, p, pairs, first, n, field):
    # n fluid steps from the fluid-step index `first`
    for s in range(first, first + n):
        pairs = integ.pairs(p, pairs)
        integ.fluid_step(p, pairs, field, s * integ.dt_fluid)
    return pairs


def _settled_doublet(extra=None, steps=45):
    """A JKR doublet released from touching, rung down in still fluid: (state, pairs)."""
    x = np.array([[1.0, 2.0, 3.0], [1.0 + 2 * RP * 0.6, 2.0 + 2 * RP * 0.8, 3.0]])
    if extra is not None:
        x = np.vstack([x, extra])
    p = S.ParticleState.at_rest(x)
    integ = _integrator("soft")
    pairs = integ.pairs(p)
    d = np.linalg.norm(p.position[pairs.j] - p.position[pairs.i], axis=1)
    pairs.contact[np.abs(d - 2 * RP) < 1e-12] = 1
    pairs = _steps(integ, p, pairs, 1, steps, np.zeros((6, 8, 8, 8)))
    return p, pairs


def _copy(pairs):
    return S.PairTable(pairs.i.copy(), pairs.j.copy(), pairs.contact.copy(), pairs.hist.copy(),
                       pairs.n)  # fmt: skip


def _flow():
    field = np.zeros((6, 8, 8, 8))
    field[0] = 0.3  # uniform u along x
    field[5] = 2.0  # uniform vorticity along z
    return field


@pytest.mark.numba
def test_rigid_deviation_is_zero_for_a_rigid_motion_and_finds_a_moving_member(rng):
    offsets = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0.3]])
    x = np.array([1.0, 1.0, 1.0]) + 2 * RP * offsets
    vc, om = rng.normal(size=3), rng.normal(size=3)
    r = x - x.mean(axis=0)
    v = vc + np.cross(om, r)
    w = np.tile(om, (4, 1))
    p = S.ParticleState(x, v, w)
    idx = np.arange(4)
    assert _deviation_of(p, idx) < 1e-13
    # member 2 slides by dv and member 3 spins by dw: the body's own V, Ω move too, so the
    # deviation is that of the numpy rigid fit, not dv itself
    p.velocity[2] += [1e-3, -2e-3, 0.0]
    p.angular_velocity[3] += [0.0, 0.0, 0.05]
    m, ip = MODEL.mass, MODEL.moment_of_inertia
    vb = p.velocity.mean(axis=0)
    ell = m * np.cross(r, p.velocity - vb).sum(axis=0) + ip * p.angular_velocity.sum(axis=0)
    inertia = m * (np.sum(r * r) * np.eye(3) - r.T @ r) + 4 * ip * np.eye(3)
    ob = np.linalg.solve(inertia, ell)
    dv = np.linalg.norm(p.velocity - vb - np.cross(ob, r), axis=1)
    dw = RP * np.linalg.norm(p.angular_velocity - ob, axis=1)
    want = max(dv.max(), dw.max())
    assert want > 1e-3
    assert abs(_deviation_of(p, idx) - want) < 1e-12 * want


def test_soft_steps_are_every_soft_every_th_fluid_step():
    dt = 0.005
    assert [_soft_step(k * dt, dt, 10) for k in (0, 1, 9, 10, 11, 4000)] == [
        True, False, False, True, False, True,
    ]  # fmt: skip
    assert all(_soft_step(k * dt, dt, 1) for k in range(5))


@pytest.mark.numba
def test_settled_doublet_crosses_the_fluid_step_as_one_rigid_body():
    p0, pairs0 = _settled_doublet()
    assert _deviation_of(p0, np.arange(2)) < 1e-5
    # set it moving and spinning as one body at the fluid's rotation ω/2
    r = p0.position - p0.position.mean(axis=0)
    om = np.array([0.0, 0.0, 1.0])
    p0.velocity[:] = np.array([0.1, 0.2, 0.0]) + np.cross(om, r)
    p0.angular_velocity[:] = om
    out = {}
    for mode in ("rigid", "soft"):
        p, pairs = p0.copy(), _copy(pairs0)
        integ = _integrator(mode)
        pairs = _steps(integ, p, pairs, 101, 1, _flow())
        out[mode] = (p, pairs, integ.counters)
    (pr, qr, cr), (ps, _qs, cs) = out["rigid"], out["soft"]
    assert cr.collision_pair_substeps == 0 and cr.collision_particle_substeps == 0
    assert cr.agglomerate_steps == cr.particle_steps // 2 == 20
    assert cs.collision_pair_substeps > 0 and cs.agglomerate_steps == 0
    # rigid: the bond keeps its length and history to round-off; soft and rigid agree
    d0 = np.linalg.norm(p0.position[1] - p0.position[0])
    assert abs(np.linalg.norm(pr.position[1] - pr.position[0]) - d0) < 1e-14
    assert qr.contact.tolist() == [1] and np.array_equal(qr.hist, pairs0.hist)
    travel = np.linalg.norm(ps.position - p0.position, axis=1).max()
    assert travel > 1e-3
    assert np.max(np.abs(pr.position - ps.position)) < 1e-3 * travel
    assert np.max(np.abs(pr.velocity.mean(axis=0) - ps.velocity.mean(axis=0))) < 1e-7
    # the drag on the members slows the orbit; the soft members' spins follow it through their
    # sliding and rolling springs, the rigid ones at once: a few % of the step's change
    dv = np.max(np.abs(ps.velocity - p0.velocity))
    assert np.max(np.abs(pr.velocity - ps.velocity)) < 0.06 * dv
    assert np.max(np.abs(pr.angular_velocity - ps.angular_velocity)) < 0.01


def _held_at(overlap_ratio):
    """The rung-down doublet at rest, its bond held at δ/δ_C = ``overlap_ratio``."""
    p, pairs = _settled_doublet()
    p.velocity[:] = 0.0
    p.angular_velocity[:] = 0.0
    axis = p.position[1] - p.position[0]
    axis /= np.linalg.norm(axis)
    centre = p.position.mean(axis=0)
    half = 0.5 * (2 * RP - overlap_ratio * MODEL.critical_overlap)
    p.position[0], p.position[1] = centre - half * axis, centre + half * axis
    assert _deviation_of(p, np.arange(2)) == 0.0
    return p, pairs


@pytest.mark.numba
@pytest.mark.parametrize("why", ["ringing", "reachable", "soft_step", "stretched", "compressed"])
def test_an_agglomerate_that_is_not_settled_free_and_off_a_soft_step_is_sub_stepped(why):
    if why == "ringing":  # just released: its bond still rings (deviation ~ 0.04)
        p, pairs = _settled_doublet(steps=2)
        assert _deviation_of(p, np.arange(2)) > 1e-2
    elif why == "reachable":  # a third particle within the search radius
        p, pairs = _settled_doublet(extra=np.array([[1.0, 2.0, 3.0 + 3.2 * RP]]))
        assert _deviation_of(p, np.arange(2)) < 1e-5
    elif why == "stretched":  # at rest in the slow end of a rebound, the neck stretched
        p, pairs = _held_at(-0.9)
    elif why == "compressed":  # at rest at the deepest compression of an impact
        p, pairs = _held_at(3.0)
    else:
        p, pairs = _settled_doublet()
    integ = _integrator("rigid", soft_every=10)
    first = 100 if why == "soft_step" else 101
    _steps(integ, p, pairs, first, 1, _flow())
    assert integ.counters.agglomerate_steps == 0
    assert integ.counters.collision_pair_substeps > 0


def test_spring_loads_are_the_pair_law_at_rest_without_touching_the_history(rng):
    from dnsdem.dem.contact_laws import pair_interaction, spring_loads

    pc = MODEL.pack()
    n = np.array([0.6, 0.8, 0.0])
    for ratio in (-0.9, -0.3, 1.2, 3.0):
        d = (2 * RP - ratio * MODEL.critical_overlap) * n
        hist = np.zeros((1, S.HIST_SIZE))
        hist[0, S.H_S_HAT] = 1.0
        # springs in the tangent plane and within their slip limits, as the pair law leaves
        # them after every step
        for c in (S.H_XI_S, S.H_XI_R):
            t = rng.normal(size=3) * 1e-7
            hist[0, c : c + 3] = t - (t @ n) * n
        hist[0, S.H_THETA_T] = 1e-6
        out = np.empty(9)
        before = hist.copy()
        spring_loads(C.KIND_JKR, pc, hist, 0, *d, out)
        assert np.array_equal(hist, before)
        # the pair law at rest, for a step of zero length: the same loads
        f, tq = np.zeros((2, 3)), np.zeros((2, 3))
        zero = np.zeros((2, 3))
        pair_interaction(C.KIND_JKR, False, pc, 0, 1, *d, zero, zero, np.ones(1, np.int8),
                         hist, 0, 0.0, 0.0, f, tq)  # fmt: skip
        scale = np.abs(f).max() + 1e-300
        assert np.allclose(out[:3], f[0], rtol=1e-10, atol=1e-12 * scale)
        assert np.allclose(-out[:3], f[1], rtol=1e-10, atol=1e-12 * scale)
        tscale = np.abs(tq).max() + 1e-300
        assert np.allclose(out[3:6], tq[0], rtol=1e-10, atol=1e-12 * tscale)
        assert np.allclose(out[6:9], tq[1], rtol=1e-10, atol=1e-12 * tscale)
        assert np.abs(out[3:]).max() > 0


def test_load_deviation_is_the_velocity_change_of_the_largest_net_load():
    loads = np.zeros((3, 6))
    loads[1, :3] = [3.0, 4.0, 0.0]  # |F| = 5
    loads[2, 3:] = [0.0, 0.0, 2.0]  # |τ| = 2
    m, ip, dt = 2.0, 0.5, 0.01
    got = ST.load_deviation(np.arange(3), loads, m, ip, RP, dt)
    assert got == pytest.approx(max(5 * dt / m, RP * 2 * dt / ip))
    assert ST.load_deviation(np.array([0]), loads, m, ip, RP, dt) == 0.0


@pytest.mark.numba
def test_settled_rigid_result_does_not_depend_on_the_thread_count(rng, smooth_flow):
    field = smooth_flow(16)
    box = 0.6
    # 300 JKR doublets released from touching and 300 free particles in a sheared flow: some
    # doublets ring down and cross steps rigidly, others meet particles
    c = S.random_positions(600, 2 * RP, box, seed=5)
    u = rng.normal(size=(300, 3))
    u *= RP / np.linalg.norm(u, axis=1)[:, None]
    x = np.vstack([c[:300] - u, c[:300] + u, c[300:]]) % box
    v0 = rng.normal(0.0, 0.1, (900, 3))
    v0[:600] = np.tile(v0[:300], (2, 1))  # a doublet's members start with one velocity
    out = []
    fluid = FluidForceModel(saffman=False, magnus=False)
    for threads in (1, 2):
        integ = I.DEMIntegrator(MODEL, fluid, box=box, dt_collision=6.25e-5,
                                interpolate_every=20, threads=threads, isolated_flight="exact",
                                settled_agglomerates="rigid", settle_speed=3e-2)  # fmt: skip
        p = S.ParticleState(x.copy(), v0.copy(), np.zeros((900, 3)))
        pairs = integ.pairs(p)
        d = np.linalg.norm(S.minimum_image(p.position[pairs.j] - p.position[pairs.i], box), axis=1)
        pairs.contact[np.abs(d - 2 * RP) < 1e-9] = 1
        assert pairs.contact.sum() == 300
        pairs = _steps(integ, p, pairs, 1, 12, field)
        out.append((p, pairs, integ.counters))
    (p1, q1, c1), (p2, q2, c2) = out
    assert c1.agglomerate_steps > 0 and c1.collision_pair_substeps > 0
    assert np.array_equal(p1.position, p2.position) and np.array_equal(p1.velocity, p2.velocity)
    assert np.array_equal(p1.angular_velocity, p2.angular_velocity)
    assert np.array_equal(q1.contact, q2.contact) and np.array_equal(q1.hist, q2.hist)
    assert c1.agglomerate_steps == c2.agglomerate_steps


def test_settled_rigid_choice_is_checked():
    with pytest.raises(ValueError, match="settled_agglomerates"):
        _integrator("sometimes")
    with pytest.raises(ValueError, match="settle_speed"):
        _integrator(settle_speed=0.0)
    with pytest.raises(ValueError, match="soft_every"):
        _integrator(soft_every=0)
    with pytest.raises(ValueError, match="isolated_flight = 'exact'"):
        I.DEMIntegrator(MODEL, FLUID, box=BOX, dt_collision=6.25e-5, settled_agglomerates="rigid")
    ghost = C.ContactModel(kind="ghost", radius=RP, density=80.0, normal=MODEL.normal,
                           lubrication=C.Lubrication(enabled=False))  # fmt: skip
    with pytest.raises(ValueError, match="soft contacts"):
        I.DEMIntegrator(ghost, FLUID, box=BOX, isolated_flight="exact",
                        settled_agglomerates="rigid")  # fmt: skip
    numerics = {"settled_agglomerates": "rigid", "isolated_flight": "substeps"}
    with pytest.raises(ValueError, match="isolated_flight = 'exact'"):
        preset("lean32-St5.8-Ad64", numerics=numerics)
    with pytest.raises(ValueError, match="soft contacts"):
        preset("lean32-St5.8-Ad64", numerics={"settled_agglomerates": "rigid"},
               physics={"contact": "hit-and-stick", "lubrication": False})  # fmt: skip
    cfg = preset("lean32-St5.8-Ad64", numerics={"settled_agglomerates": "rigid"})
    assert cfg.numerics.soft_every == 10 and cfg.numerics.settle_speed == 1e-3


def test_auto_is_the_rigid_crossing_where_it_applies_and_soft_elsewhere():
    from dnsdem.config import NumericsSection, settled_stepping

    assert NumericsSection().settled_agglomerates == "auto"
    assert preset("lean32-St5.8-Ad64").settled_stepping == "rigid"  # JKR, exact flight
    substeps = preset("lean32-St5.8-Ad64", numerics={"isolated_flight": "substeps"})
    assert substeps.settled_stepping == "soft"
    stick = preset("lean32-St5.8-Ad64", physics={"contact": "hit-and-stick", "lubrication": False})
    assert stick.settled_stepping == "soft"
    soft = preset("lean32-St5.8-Ad64", numerics={"settled_agglomerates": "soft"})
    assert soft.settled_stepping == "soft"
    for contact, flight, expected in (
        ("jkr", "exact", "rigid"), ("elastic", "exact", "rigid"), ("ghost", "exact", "soft"),
        ("jkr", "substeps", "soft"), ("hit-and-stick", "exact", "soft"),
    ):  # fmt: skip
        assert settled_stepping("auto", contact, flight) == expected
        assert settled_stepping("soft", contact, flight) == "soft"
    # the integrator holds the stepping it chose
    assert _integrator("auto").settled_agglomerates == "rigid"
    auto_substeps = I.DEMIntegrator(MODEL, FLUID, box=BOX, dt_collision=6.25e-5)
    assert auto_substeps.settled_agglomerates == "soft"
    assert (
        I.DEMIntegrator(
            MODEL, FLUID, box=BOX, dt_collision=6.25e-5, settled_agglomerates="auto"
        ).settled_agglomerates
        == "soft"
    )


def test_a_resumed_auto_scene_matches_a_checkpoint_of_the_stepping_it_chose():
    from dnsdem.dem.simulation import _physics_of

    auto = preset("lean32-St5.8-Ad64").as_dict()
    rigid = preset("lean32-St5.8-Ad64", numerics={"settled_agglomerates": "rigid"}).as_dict()
    soft = preset("lean32-St5.8-Ad64", numerics={"settled_agglomerates": "soft"}).as_dict()
    assert _physics_of(auto) == _physics_of(rigid)
    assert _physics_of(auto) != _physics_of(soft)
