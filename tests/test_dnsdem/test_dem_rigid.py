"""Rigid agglomerates of the hit-and-stick kind: the rigid-body laws against numpy/scipy
references, and the analytic twins of the integrator (sticking head-on and off-centre
collisions, free rotation, a doublet relaxing in a uniform flow, the extent check)."""

import math

import numba
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dnsdem.dem import contact as C
from dnsdem.dem import integrator as I
from dnsdem.dem import rigid as R
from dnsdem.dem import state as S
from dnsdem.dem.agglomerates import component_labels
from dnsdem.dem.fluid_forces import FluidForceModel

RP = 0.01
MODEL = C.ContactModel(
    kind="hit-and-stick",
    radius=RP,
    density=80.0,
    normal=C.NormalElastic(1e6, 0.3, 1.0),
    lubrication=C.Lubrication(enabled=False),
)
M = MODEL.mass
IP = MODEL.moment_of_inertia

_rotate = numba.njit(R.rotate)
_solve = numba.njit(R.solve_inertia)
_moments = numba.njit(R.body_moments)
_step = numba.njit(R.body_step)
_shift = numba.njit(R.touching_shift)
_bodies = numba.njit(R.bodies_from_bonds)
_merge = numba.njit(R.merge_bodies)


# --- numpy references ----------------------------------------------------------------------
def _ref_moments(x, v, w):
    xc = x.mean(axis=0)
    vc = v.mean(axis=0)
    r = x - xc
    ell = M * np.cross(r, v - vc).sum(axis=0) + IP * w.sum(axis=0)
    inertia = M * (np.sum(r * r) * np.eye(3) - r.T @ r) + len(x) * IP * np.eye(3)
    return xc, vc, r, ell, inertia


def _angular_momentum(x, v, w):
    """Total angular momentum about the total centre of mass (unwrapped x)."""
    return _ref_moments(x, v, w)[3]


def _sym(a):
    xx, yy, zz, xy, xz, yz = a
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


# --- the laws ------------------------------------------------------------------------------
@pytest.mark.numba
def test_rodrigues_rotation_matches_scipy(rng):
    for scale in (0.0, 1e-9, 1e-3, 0.7, 3.0, 10.0):
        for _ in range(5):
            r = rng.normal(size=3)
            th = rng.normal(size=3) * scale
            got = np.array(_rotate(*r, *th))
            ref = Rotation.from_rotvec(th).apply(r)
            assert np.max(np.abs(got - ref)) < 1e-14 * np.linalg.norm(r) * max(1.0, scale)
            assert abs(np.linalg.norm(got) / np.linalg.norm(r) - 1.0) < 1e-15 * 4


@pytest.mark.numba
def test_inertia_solve_matches_numpy(rng):
    for _ in range(10):
        a = rng.normal(size=(3, 3))
        s = a @ a.T + 0.1 * np.eye(3)
        packed = np.array([s[0, 0], s[1, 1], s[2, 2], s[0, 1], s[0, 2], s[1, 2]])
        ell = rng.normal(size=3)
        got = np.array(_solve(packed, *ell))
        assert np.max(np.abs(got - np.linalg.solve(s, ell))) < 1e-12 * np.linalg.norm(got)


def _cluster(rng, n=5, box=1.0, at=0.999):
    # a random non-rigid state of n members near a box corner (periodic unwrapping exercised)
    x = at + rng.uniform(-0.02, 0.02, (n, 3))
    return x, rng.normal(0.0, 0.2, (n, 3)), rng.normal(0.0, 5.0, (n, 3)), x % box


@pytest.mark.numba
def test_body_moments_match_numpy_reference(rng):
    x, v, w, xw = _cluster(rng)
    idx = np.array([3, 0, 1, 2, 4])
    rel = np.zeros((5, 3))
    b = np.zeros(R.N_BODY)
    _moments(idx, xw, v, w, M, IP, 1.0, rel, b)
    xc, vc, r, ell, inertia = _ref_moments(x, v, w)
    assert b[R.B_MASS] == 5 * M
    assert np.max(np.abs(_wrap(b[R.B_X : R.B_X + 3] - xc))) < 1e-15
    assert np.max(np.abs(rel - r)) < 1e-15
    assert np.max(np.abs(b[R.B_V : R.B_V + 3] - vc)) < 1e-15
    assert np.max(np.abs(b[R.B_L : R.B_L + 3] - ell)) < 1e-12 * np.max(np.abs(ell))
    assert np.max(np.abs(_sym(b[R.B_INERTIA : R.B_INERTIA + 6]) - inertia)) < 1e-12 * IP
    assert abs(b[R.B_EXTENT] - np.max(np.ptp(x, axis=0))) < 1e-15


def _wrap(d):
    return S.minimum_image(d, 1.0)


@pytest.mark.numba
def test_body_step_matches_numpy_reference(rng):
    x, v, w, xw = _cluster(rng)
    idx = np.arange(5)
    f = rng.normal(0.0, 1e-4, (5, 3))
    tau = rng.normal(0.0, 1e-7, (5, 3))
    dt = 2.5e-4
    rel = np.zeros((5, 3))
    b = np.zeros(R.N_BODY)
    xt, vt, wt = np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3))
    _moments(idx, xw, v, w, M, IP, 1.0, rel, b)
    _step(idx, f, tau, M, IP, dt, rel, b, xt, vt, wt)
    # reference: kick V, L; rotate by I⁻¹L′ dt; drift X; Ω′ = I′⁻¹L′
    xc, vc, r, ell, inertia = _ref_moments(x, v, w)
    v1 = vc + dt * f.sum(axis=0) / (5 * M)
    l1 = ell + dt * (np.cross(r, f).sum(axis=0) + tau.sum(axis=0))
    r1 = Rotation.from_rotvec(np.linalg.solve(inertia, l1) * dt).apply(r)
    x1 = xc + dt * v1 + r1
    inertia1 = M * (np.sum(r1 * r1) * np.eye(3) - r1.T @ r1) + 5 * IP * np.eye(3)
    om1 = np.linalg.solve(inertia1, l1)
    assert np.max(np.abs(_wrap(xt - x1))) < 1e-15
    assert np.max(np.abs(vt - (v1 + np.cross(om1, r1)))) < 1e-12
    assert np.max(np.abs(wt - om1)) < 1e-12 * np.max(np.abs(om1))
    # the state after the step is rigid, and its angular momentum is L′
    assert np.max(np.abs(_angular_momentum(x1, vt, wt) - l1)) < 1e-12 * np.max(np.abs(l1))
    d0 = np.linalg.norm(r[:, None] - r[None], axis=2)
    d1 = np.linalg.norm(x1[:, None] - x1[None], axis=2)
    assert np.max(np.abs(d1 - d0)) < 1e-15


@pytest.mark.numba
def test_touching_shift_rewinds_along_the_approach_or_pushes_along_centres():
    d = np.array([0.019, 0.004, 0.0])
    u = np.array([-0.3, 0.05, 0.02])
    e = np.array(_shift(*d, *u, 2 * RP, 1.0))
    assert abs(np.linalg.norm(d + e) - 2 * RP) < 1e-15
    assert np.linalg.norm(np.cross(e, u)) < 1e-15 * np.linalg.norm(e) * np.linalg.norm(u)
    assert np.dot(e, u) < 0  # back along the approach
    # moving apart, or a rewind longer than allowed: along the line of centres
    for uu, rewind in ((-u, 1.0), (u, 1e-6)):
        e = np.array(_shift(*d, *uu, 2 * RP, rewind))
        assert abs(np.linalg.norm(d + e) - 2 * RP) < 1e-15
        assert np.linalg.norm(np.cross(e, d)) < 1e-17
    assert _shift(0.03, 0.0, 0.0, -1.0, 0.0, 0.0, 2 * RP, 1.0) == (0.0, 0.0, 0.0)


@pytest.mark.numba
def test_bodies_from_bonds_and_sorted_merge(rng):
    n = 40
    pi = rng.integers(0, n, 30)
    pj = rng.integers(0, n, 30)
    keep = pi < pj
    pi, pj = pi[keep], pj[keep]
    contact = (rng.uniform(size=pi.size) < 0.6).astype(np.int8)
    root, nxt, size = (np.empty(n, np.int64) for _ in range(3))
    _bodies(pi, pj, contact, n, root, nxt, size)
    labels = component_labels(n, pi[contact == 1], pj[contact == 1])
    for q in range(n):
        same = np.nonzero(labels == labels[q])[0]
        assert root[q] == same[0] and size[root[q]] == same.size
        chain, a = [], root[q]
        while a >= 0:
            chain.append(a)
            a = nxt[a]
        assert chain == list(same)  # ascending member list
    ra, rb = 5, 3
    _bodies(pi[:0], pj[:0], contact[:0], n, root, nxt, size)
    nxt[3], nxt[9] = 9, -1  # body {3, 9}
    root[9], size[3] = 3, 2
    nxt[5], nxt[7] = 7, -1  # body {5, 7}
    root[7], size[5] = 5, 2
    new = _merge(ra, rb, root, nxt, size)
    chain, a = [], new
    while a >= 0:
        chain.append(a)
        a = nxt[a]
    assert new == 3 and chain == [3, 5, 7, 9] and size[3] == 4
    assert all(root[q] == 3 for q in chain)


# --- the integrator ------------------------------------------------------------------------
def _run(integ, p, n_steps, field=None, pairs=None):
    pairs = integ.pairs(p) if pairs is None else pairs
    events = []
    for s in range(n_steps):
        pairs = integ.pairs(p, pairs)
        events.append(integ.fluid_step(p, pairs, field, s * integ.dt_fluid))
    return pairs, events


def _unwrapped(p, box):
    return p.position[0] + S.minimum_image(p.position - p.position[0], box)


def _bond_touching(integ, p, tol=1e-12):
    pairs = integ.pairs(p)
    d = np.linalg.norm(
        S.minimum_image(p.position[pairs.j] - p.position[pairs.i], integ.box), axis=1
    )
    pairs.contact[np.abs(d - 2 * RP) < tol] = 1
    return pairs


@pytest.mark.numba
def test_head_on_collision_sticks_with_the_mean_velocity():
    integ = I.DEMIntegrator(MODEL, None, box=1.0)
    x = np.array([[0.99, 0.5, 0.5], [0.99 + 2 * RP + 1e-4, 0.5, 0.5]]) % 1.0  # across x = 1
    p = S.ParticleState(x, np.array([[0.3, 0, 0], [-0.1, 0, 0]]), np.zeros((2, 3)))
    pairs, events = _run(integ, p, 3)
    ev = [e for e in events if len(e)]
    assert len(ev) == 1 and list(ev[0].kind) == [1] and ev[0].event_id[0] == 0
    assert abs(ev[0].normal_velocity[0] - 0.4) < 1e-12
    assert pairs.contact.tolist() == [1]
    assert np.max(np.abs(p.velocity - [0.1, 0.0, 0.0])) < 1e-12  # momentum 0.2 m
    assert np.max(np.abs(p.velocity.sum(axis=0) - [0.2, 0, 0])) < 1e-12
    assert np.max(np.abs(p.angular_velocity)) < 1e-12
    d = np.linalg.norm(S.minimum_image(p.position[1] - p.position[0], 1.0))
    assert abs(d - 2 * RP) < 1e-12  # moved apart to touching
    assert integ.counters.agglomerate_steps > 0 and integ.counters.collision_particle_substeps == 0


@pytest.mark.numba
def test_off_centre_collision_conserves_momentum_and_angular_momentum(rng):
    box = 1.0
    integ = I.DEMIntegrator(MODEL, None, box=box)
    # a spinning doublet (rigid state) hit off-centre by a spinning particle
    xd = np.array([[0.5, 0.5, 0.5], [0.5, 0.5 + 2 * RP, 0.5]])
    om = np.array([0.0, 2.0, 5.0])
    vd = np.array([0.05, 0.0, 0.01]) + np.cross(om, xd - xd.mean(axis=0))
    x = np.vstack([xd, [0.5 + 2 * RP + 3e-4, 0.5 + 0.7 * RP, 0.503]])
    v = np.vstack([vd, [-0.25, 0.02, -0.01]])
    w = np.vstack([om, om, [1.0, -3.0, 2.0]])
    p = S.ParticleState(x, v, w)
    pairs = _bond_touching(integ, p)
    assert pairs.contact.sum() == 1
    p0 = M * p.velocity.sum(axis=0)
    l0 = _angular_momentum(_unwrapped(p, box), p.velocity, p.angular_velocity)
    pairs, events = _run(integ, p, 2, pairs=pairs)
    assert sum(len(e) for e in events) == 1 and pairs.contact.sum() == 2
    scale = M * 0.25 * RP  # m |v| r_p
    assert np.max(np.abs(M * p.velocity.sum(axis=0) - p0)) < 1e-12 * M * 0.25
    l1 = _angular_momentum(_unwrapped(p, box), p.velocity, p.angular_velocity)
    assert np.max(np.abs(l1 - l0)) < 1e-10 * scale
    assert np.ptp(p.angular_velocity, axis=0).max() == 0.0  # one rigid body: one Ω
    assert np.linalg.norm(p.angular_velocity[0] - om) > 1.0  # the impact changed it


@pytest.mark.numba
def test_free_rotating_agglomerate_keeps_distances_and_angular_momentum():
    box = 1.0
    integ = I.DEMIntegrator(MODEL, None, box=box)
    # a bent chain (no symmetry axis) crossing the periodic boundary while it tumbles
    x = 0.995 + 2 * RP * np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1.0]])
    om = np.array([3.0, -20.0, 40.0])  # not along a principal axis: Ω precesses
    v = np.array([0.1, 0.05, -0.02]) + np.cross(om, x - x.mean(axis=0))
    p = S.ParticleState(x % box, v, np.tile(om, (4, 1)))
    pairs = _bond_touching(integ, p)
    assert pairs.contact.sum() == 3
    d0 = np.linalg.norm(x[:, None] - x[None], axis=2)
    l0 = _angular_momentum(x, v, p.angular_velocity)
    _run(integ, p, 20, pairs=pairs)
    xu = _unwrapped(p, box)
    d1 = np.linalg.norm(xu[:, None] - xu[None], axis=2)
    assert np.max(np.abs(d1 - d0)) < 1e-12
    l1 = _angular_momentum(xu, p.velocity, p.angular_velocity)
    assert np.max(np.abs(l1 - l0)) < 1e-12 * np.linalg.norm(l0)
    assert np.linalg.norm(p.angular_velocity[0] - om) > 1e-2 * np.linalg.norm(om)
    assert np.max(np.abs(p.velocity.mean(axis=0) - [0.1, 0.05, -0.02])) < 1e-14
    drift = S.minimum_image(xu.mean(axis=0) - x.mean(axis=0), box) - 0.1 * np.array(
        [0.1, 0.05, -0.02]
    )
    assert np.max(np.abs(drift)) < 1e-13


@pytest.mark.numba
def test_doublet_in_uniform_flow_relaxes_like_one_body_with_twice_the_drag():
    fluid = FluidForceModel(volume_fraction=0.0, saffman=False, magnus=False)
    box = 2 * math.pi
    integ = I.DEMIntegrator(MODEL, fluid, box=box)
    field = np.zeros((6, 8, 8, 8))
    field[0] = 0.3
    x = np.array([[1.0, 2.0, 3.0], [1.0 + 2 * RP * 0.6, 2.0 + 2 * RP * 0.8, 3.0]])
    p = S.ParticleState.at_rest(x)
    pairs = _bond_touching(integ, p)
    assert pairs.contact.sum() == 1
    steps = 40
    _run(integ, p, steps, field, pairs=pairs)
    tau = fluid.response_time(80.0)  # M/(2·3πμd) = m/(3πμd) = τ_p
    t = steps * integ.dt_fluid
    exact_discrete = 0.3 * (1 - (1 - integ.dt_particle / tau) ** (steps * integ.n_particle))
    assert np.max(np.abs(p.velocity[:, 0] - exact_discrete)) < 1e-12
    assert np.max(np.abs(p.velocity[:, 0] / (0.3 * (1 - math.exp(-t / tau))) - 1)) < 1e-3
    assert np.max(np.abs(p.angular_velocity)) < 1e-15
    assert abs(np.linalg.norm(p.position[1] - p.position[0]) - 2 * RP) < 1e-12


@pytest.mark.numba
def test_agglomerate_reaching_half_the_box_stops_the_run():
    box = 0.08  # search radius 0.035 < box/2
    integ = I.DEMIntegrator(MODEL, None, box=box)
    x = np.array([[0.01, 0.04, 0.04], [0.03, 0.04, 0.04], [0.05, 0.04, 0.04]])
    p = S.ParticleState.at_rest(x)
    pairs = _bond_touching(integ, p)
    assert pairs.contact.sum() == 2
    with pytest.raises(I.IntegrationError, match="half the periodic box"):
        _run(integ, p, 1, pairs=pairs)


def _assert_same_runs(a, b):
    # (x, v, w, contact, events per step) of two runs: equal bit for bit
    for u, w in zip(a[:4], b[:4], strict=True):
        assert np.array_equal(u, w)
    for ea, eb in zip(a[4], b[4], strict=True):
        assert np.array_equal(ea.time, eb.time) and np.array_equal(ea.i, eb.i)
        assert np.array_equal(ea.normal_velocity, eb.normal_velocity)


@pytest.mark.numba
def test_rigid_result_does_not_depend_on_the_thread_count(rng, smooth_flow):
    field = smooth_flow(16)
    box = 0.6
    # 400 bonded doublets (bodies in parallel chunks) and 400 free particles, colliding
    c = S.random_positions(800, 2 * RP, box, seed=3)
    u = rng.normal(size=(400, 3))
    u *= RP / np.linalg.norm(u, axis=1)[:, None]
    x = np.vstack([c[:400] - u, c[:400] + u, c[400:]]) % box
    v = rng.normal(0.0, 0.5, (1200, 3))
    fluid = FluidForceModel(saffman=False, magnus=False)
    out = []
    for threads in (1, 2):
        integ = I.DEMIntegrator(MODEL, fluid, box=box, interpolate_every=20, threads=threads)
        p = S.ParticleState(x.copy(), v.copy(), np.zeros((1200, 3)))
        pairs = _bond_touching(integ, p, tol=1e-9)
        assert pairs.contact.sum() == 400
        pairs, events = _run(integ, p, 5, field, pairs=pairs)
        out.append((p.position, p.velocity, p.angular_velocity, pairs.contact, events))
    assert sum(len(e) for e in out[0][4]) > 5 and out[0][3].sum() > 405
    _assert_same_runs(out[0], out[1])


@pytest.mark.numba
@pytest.mark.parametrize("interpolate_every", [1, 20])
def test_free_bodies_at_once_are_bit_identical_to_stepping_them_with_everyone(
    rng, smooth_flow, interpolate_every
):
    field = smooth_flow(16)
    box = 0.6
    # 200 doublets, an L-shaped triplet (its two ends are an unbonded pair 2√2 r_p apart,
    # which must not keep it from being free) and 200 single particles, colliding
    corner = np.array([[0.3, 0.3, 0.3], [0.3 + 2 * RP, 0.3, 0.3], [0.3, 0.3 + 2 * RP, 0.3]])
    c = S.random_positions(480, 2 * RP, box, seed=5)
    c = c[np.linalg.norm(S.minimum_image(c - corner[0], box), axis=1) > 0.1][:400]
    u = rng.normal(size=(200, 3))
    u *= RP / np.linalg.norm(u, axis=1)[:, None]
    x = np.vstack([c[:200] - u, c[:200] + u, c[200:], corner]) % box
    n = len(x)
    v = rng.normal(0.0, 0.5, (n, 3))
    v[-3:] = 0.02
    fluid = FluidForceModel(saffman=False, magnus=False)
    out = []
    for at_once in (True, False):
        integ = I.DEMIntegrator(MODEL, fluid, box=box, interpolate_every=interpolate_every)
        integ._kernel = R.make_rigid_step_kernel(True, False, False, at_once)
        p = S.ParticleState(x.copy(), v.copy(), np.zeros((n, 3)))
        pairs = _bond_touching(integ, p, tol=1e-9)
        assert pairs.contact.sum() == 202
        if at_once:  # bodies with no unbonded pair at the start: free from the first step
            free_pair = pairs.contact == 0
            touched = np.zeros(n, bool)
            touched[pairs.i[free_pair]] = touched[pairs.j[free_pair]] = True
            lone = ~touched[:200] & ~touched[200:400]
            ends = (pairs.i == n - 2) & (pairs.j == n - 1)
            assert lone.sum() >= 20 and ends.sum() == 1 and pairs.contact[ends] == 0
        pairs, events = _run(integ, p, 6, field, pairs=pairs)
        out.append((p.position, p.velocity, p.angular_velocity, pairs.contact, events, integ))
    assert sum(len(e) for e in out[0][4]) > 5 and out[0][3].sum() > 205
    _assert_same_runs(out[0], out[1])
    for name in ("particle_steps", "free_particle_steps", "agglomerate_steps"):
        assert getattr(out[0][5].counters, name) == getattr(out[1][5].counters, name)


def test_rigid_kernel_is_its_own_specialisation_and_lubrication_is_rejected():
    a = I.make_fluid_step_kernel(C.KIND_STICK, False, False, False, False)
    assert a is R.make_rigid_step_kernel(False, False, False)
    assert a is not I.make_fluid_step_kernel(C.KIND_JKR, False, False, False, False)
    lub = C.ContactModel(
        kind="hit-and-stick", radius=RP, density=80.0, normal=C.NormalElastic(1e6, 0.3, 1.0)
    )
    with pytest.raises(ValueError, match="lubrication"):
        I.DEMIntegrator(lub, None)
    # no bond oscillation to resolve: any dt_C is accepted
    I.DEMIntegrator(MODEL, None, box=1.0, dt_collision=2.5e-4)


# --- one exact step per fluid step for free bodies (isolated_flight = "exact") -------------
_propagators = numba.njit(R.drag_propagators)
_body_flight = numba.njit(R.body_exact_flight)


def _scratch(n):
    return np.empty((R.N_WORK, 6, 6)), np.empty((5, 6)), np.empty((n, 3))


@pytest.mark.parametrize("scale", [1e-3, 0.3, 5.0, 300.0])
def test_drag_propagators_match_the_augmented_matrix_exponential(rng, scale):
    from scipy.linalg import expm

    a = rng.normal(size=(6, 6))
    k = a @ a.T * scale / 6 + 0.1 * scale * np.eye(6)
    dt = 0.7
    e, j1, j2 = (np.empty((6, 6)) for _ in range(3))
    _propagators(k, dt, e, j1, j2, np.empty((3, 6, 6)))
    # exp of [[−K, 1, 0], [0, 0, 1], [0, 0, 0]] dt holds e, j1 and j2 in its first block row
    z = np.zeros((18, 18))
    z[:6, :6] = -k
    z[:6, 6:12] = np.eye(6)
    z[6:12, 12:] = np.eye(6)
    ref = expm(z * dt)[:6]
    # each against its scale at K = 0: 1, dt and dt²/2
    for got, want, unit in ((e, ref[:, :6], 1.0), (j1, ref[:, 6:12], dt), (j2, ref[:, 12:], dt**2)):
        assert np.max(np.abs(got - want)) < 1e-13 * unit


def _member_load(x_rel, y, c, held, u, omega, c_rot):
    # plain numpy: total force and torque about X on the members for the body motion y = (V, Ω)
    v = y[:3] + np.cross(y[3:], x_rel)
    f = c[:, None] * (u - v) + held
    t = np.cross(x_rel, f).sum(axis=0) + c_rot * (0.5 * omega - y[3:]).sum(axis=0)
    return np.concatenate([f.sum(axis=0), t])


def test_body_exact_flight_solves_the_frozen_body_equations_as_scipy_does(rng):
    from scipy.linalg import expm
    from scipy.spatial.transform import Rotation as Rot

    # a bent triplet with different drags, lift and vorticity per member, no Taylor term
    box = 1.0
    x = 0.5 + 2 * RP * np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.0]])
    om0 = np.array([3.0, -2.0, 5.0])
    v = np.array([0.1, -0.05, 0.02]) + np.cross(om0, x - x.mean(axis=0))
    w = np.tile(om0, (3, 1))
    idx = np.arange(3)
    rel = np.zeros((3, 3))
    b = np.empty(R.N_BODY)
    _moments(idx, x, v, w, M, IP, box, rel, b)
    c = np.array([1.0, 1.2, 0.9]) * 3 * math.pi * 1e-3 * 2 * RP
    held = rng.normal(0.0, 1e-5, (3, 3))
    uo = np.hstack([rng.normal(0.0, 0.3, (3, 3)), rng.normal(0.0, 4.0, (3, 3))])
    c_rot = math.pi * 1e-3 * (2 * RP) ** 3
    dt = 0.05
    x1, v1, w1, fav = x.copy(), v.copy(), w.copy(), np.zeros((3, 3))
    r0 = rel.copy()
    _body_flight(idx, c, held, uo, np.zeros((1, 9)), False, c_rot, M, IP, dt, rel, b, x1, v1,
                 w1, box, fav, *_scratch(3))  # fmt: skip
    # reference: 𝕄 dy/dt = g − R y with R and g assembled from the member load itself
    inertia = M * np.sum(np.sum(r0**2, axis=1)[:, None, None] * np.eye(3) -
                         r0[:, :, None] * r0[:, None, :], axis=0) + 3 * IP * np.eye(3)  # fmt: skip
    mass = np.zeros((6, 6))
    mass[:3, :3] = 3 * M * np.eye(3)
    mass[3:, 3:] = inertia
    g = _member_load(r0, np.zeros(6), c, held, uo[:, :3], uo[:, 3:], c_rot)
    res = np.column_stack(
        [g - _member_load(r0, col, c, held, uo[:, :3], uo[:, 3:], c_rot) for col in np.eye(6)]
    )
    k = np.linalg.solve(mass, res)
    z = np.zeros((14, 14))  # y, ∫y and the constant load in one linear system
    z[:6, :6] = -k
    z[:6, 12] = np.linalg.solve(mass, g)
    z[6:12, :6] = np.eye(6)
    y0 = np.concatenate([v.mean(axis=0), om0])
    sol = expm(z * dt) @ np.concatenate([y0, np.zeros(6), [1.0, 0.0]])
    y1, yi = sol[:6], sol[6:12]
    assert np.max(np.abs(v1 - (y1[:3] + np.cross(y1[3:], rel)))) < 1e-12
    assert np.max(np.abs(w1 - y1[3:])) < 1e-12 * np.linalg.norm(y1[3:])
    assert np.max(np.abs(rel - Rot.from_rotvec(yi[3:]).apply(r0))) < 1e-15
    assert np.max(np.abs(x1 - (x.mean(axis=0) + yi[:3] + rel))) < 1e-14
    # the mean member forces are the body's momentum change
    assert np.max(np.abs(fav.sum(axis=0) * dt - 3 * M * (y1[:3] - y0[:3]))) < 1e-12 * M
    d0 = np.linalg.norm(r0[:, None] - r0[None], axis=2)
    assert np.max(np.abs(np.linalg.norm(rel[:, None] - rel[None], axis=2) - d0)) < 1e-15


@pytest.mark.numba
def test_free_doublet_in_uniform_flow_takes_the_exact_relaxation_in_one_step():
    fluid = FluidForceModel(volume_fraction=0.0, saffman=False, magnus=False)
    box = 2 * math.pi
    integ = I.DEMIntegrator(MODEL, fluid, box=box, isolated_flight="exact")
    field = np.zeros((6, 8, 8, 8))
    field[0] = 0.3
    field[5] = 2.0  # uniform vorticity along z: the doublet spins up to ω/2
    x = np.array([[1.0, 2.0, 3.0], [1.0 + 2 * RP * 0.6, 2.0 + 2 * RP * 0.8, 3.0]])
    p = S.ParticleState.at_rest(x)
    pairs = _bond_touching(integ, p)
    steps = 40
    _run(integ, p, steps, field, pairs=pairs)
    tau = fluid.response_time(80.0)
    t = steps * integ.dt_fluid
    vc = p.velocity.mean(axis=0)
    assert abs(vc[0] / (0.3 * (1 - math.exp(-t / tau))) - 1) < 1e-12
    assert np.max(np.abs(vc[1:])) < 1e-15
    # about z the doublet's rotational drag is 2c_r + c d²/2 (its members move with Ω × r)
    c = 3 * math.pi * 1e-3 * 2 * RP
    c_rot = math.pi * 1e-3 * (2 * RP) ** 3
    i_z = 2 * IP + 2 * M * RP**2
    rate = (2 * c_rot + 2 * c * RP**2) / i_z
    want = c_rot * 2.0 / (2 * c_rot + 2 * c * RP**2) * (1 - math.exp(-rate * t))
    assert abs(p.angular_velocity[0, 2] / want - 1) < 1e-9
    assert abs(np.linalg.norm(p.position[1] - p.position[0]) - 2 * RP) < 1e-12
    assert integ.counters.agglomerate_steps == steps * integ.n_particle


@pytest.mark.numba
def test_exact_body_flight_agrees_with_the_particle_steps_in_a_sheared_flow(smooth_flow):
    # one free triplet, u extrapolated between interpolations: the exact step against 20 steps
    field = smooth_flow(16)
    fluid = FluidForceModel()
    box = 2 * math.pi
    x = np.array([1.0, 2.0, 3.0]) + 2 * RP * np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.0]])
    v0 = np.array([0.2, -0.1, 0.05])
    out = []
    for flight in ("exact", "substeps"):
        integ = I.DEMIntegrator(MODEL, fluid, box=box, interpolate_every=20,
                                isolated_flight=flight)  # fmt: skip
        p = S.ParticleState(x.copy(), np.tile(v0, (3, 1)), np.zeros((3, 3)))
        pairs = _bond_touching(integ, p)
        _run(integ, p, 1, field, pairs=pairs)
        out.append((p.position.copy(), p.velocity.copy(), p.angular_velocity.copy()))
    (xe, ve, we), (xs, vs, ws) = out
    travel = np.linalg.norm(xs - x, axis=1).max()
    assert np.max(np.abs(xe - xs)) < 2e-3 * travel
    assert np.max(np.abs(ve - vs)) < 0.05 * np.max(np.abs(vs - v0))
    assert np.max(np.abs(we - ws)) < 0.05 * np.max(np.abs(ws))


def test_body_exact_flight_of_one_sphere_is_the_particles_exact_flight(rng):
    x = np.array([[0.3, 0.4, 0.5]])
    v = rng.normal(0.0, 0.2, (1, 3))
    w = rng.normal(0.0, 3.0, (1, 3))
    uo = np.hstack([rng.normal(0.0, 0.3, (1, 3)), rng.normal(0.0, 4.0, (1, 3))])
    c = np.array([3 * math.pi * 1e-3 * 2 * RP])
    held = rng.normal(0.0, 1e-5, (1, 3))
    c_rot = math.pi * 1e-3 * (2 * RP) ** 3
    rel = np.zeros((1, 3))
    b = np.empty(R.N_BODY)
    _moments(np.arange(1), x, v, w, M, IP, 1.0, rel, b)
    dt = 0.05
    x1, v1, w1, fav = x.copy(), v.copy(), w.copy(), np.zeros((1, 3))
    _body_flight(np.arange(1), c, held, uo, np.zeros((1, 9)), False, c_rot, M, IP, dt, rel, b,
                 x1, v1, w1, 1.0, fav, *_scratch(1))  # fmt: skip
    rate, rate_r = c[0] / M, c_rot / IP
    term = uo[0, :3] + held[0] / c[0]
    e = math.exp(-rate * dt)
    assert np.max(np.abs(v1[0] - (term + (v[0] - term) * e))) < 1e-14
    want_x = x[0] + term * dt + (v[0] - term) * (1 - e) / rate
    assert np.max(np.abs(x1[0] - want_x)) < 1e-15
    half = 0.5 * uo[0, 3:]
    assert np.max(np.abs(w1[0] - (half + (w[0] - half) * math.exp(-rate_r * dt)))) < 1e-13


@pytest.mark.numba
def test_free_bodies_in_one_exact_step_bond_nothing_inside_themselves(smooth_flow):
    # an L-shaped triplet, free, beside a pair of approaching single particles: its two ends
    # (2√2 r_p apart, unbonded) never touch, and only the singles' collision is an event
    field = smooth_flow(16)
    fluid = FluidForceModel(saffman=False, magnus=False)
    box = 2 * math.pi
    corner = np.array([[1.0, 1.0, 1.0], [1.0 + 2 * RP, 1.0, 1.0], [1.0, 1.0 + 2 * RP, 1.0]])
    singles = np.array([[3.0, 3.0, 3.0], [3.0 + 2 * RP + 2e-3, 3.0, 3.0]])
    x = np.vstack([corner, singles])
    v = np.zeros((5, 3))
    v[3, 0], v[4, 0] = 0.3, -0.3
    integ = I.DEMIntegrator(MODEL, fluid, box=box, interpolate_every=20, isolated_flight="exact")
    p = S.ParticleState(x, v, np.zeros((5, 3)))
    pairs = _bond_touching(integ, p)
    assert pairs.contact.sum() == 2
    pairs, events = _run(integ, p, 4, field, pairs=pairs)
    ends = (pairs.i == 1) & (pairs.j == 2)
    assert ends.sum() == 1 and pairs.contact[ends].tolist() == [0]
    formed = [(int(e.i[k]), int(e.j[k])) for e in events for k in range(len(e))]
    assert formed == [(3, 4)]
    assert integ.counters.agglomerate_steps > 0
