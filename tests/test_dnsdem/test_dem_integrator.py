"""Multiple-time-step integrator: head-on collisions through the roll-back path, an elastic
gas conserving energy, Stokes relaxation in a frozen uniform flow, ghosts, error stops."""

import math

import numpy as np
import pytest

from dnsdem.dem import contact as C
from dnsdem.dem import integrator as I
from dnsdem.dem import soft_kernel
from dnsdem.dem import state as S
from dnsdem.dem.fluid_forces import FluidForceModel
from smolagg import collision

RP = 0.01


def _model(alpha=0.2, gamma=1.0, kind="jkr", friction=0.3, lub=False):
    return C.ContactModel(
        kind=kind,
        radius=RP,
        density=80.0,
        normal=C.NormalElastic(1e6, 0.3, gamma),
        damping=C.NormalDamping(alpha),
        sliding=C.Sliding(friction=friction),
        lubrication=C.Lubrication(enabled=lub),
    )


def _run(integ, p, n_steps, field=None, t0=0.0):
    pairs = integ.pairs(p)
    events = []
    for s in range(n_steps):
        pairs = integ.pairs(p, pairs)
        events.append(integ.fluid_step(p, pairs, field, t0 + s * integ.dt_fluid))
    return pairs, events


@pytest.mark.parametrize(("b", "alpha"), [(0.2, 0.2), (0.35, 0.3), (0.6, 0.0), (0.9, 0.1)])
def test_head_on_through_rollback_matches_smolagg(b, alpha):
    v = 0.2
    b1 = _model(alpha, 1.0).collision_parameter(v)
    m = _model(alpha, (b / b1) ** 1.2)
    dt_c = m.contact_time(v) / 1000
    dt_p = 40 * dt_c
    integ = I.DEMIntegrator(m, None, box=1.0, dt_fluid=20 * dt_p, dt_particle=dt_p,
                            dt_collision=dt_c)  # fmt: skip
    # start beyond the flag gap: free flights first, then the contact forms in a rolled-back step,
    # across the periodic boundary
    x = np.array([[0.99, 0.5, 0.5], [0.99 + 2 * RP + 2e-4 + 1.5 * v * dt_p, 0.5, 0.5]])
    x %= 1.0
    p = S.ParticleState(x, np.array([[v / 2, 0, 0], [-v / 2, 0, 0]]), np.zeros((2, 3)))
    pairs, events = _run(integ, p, 6)
    ev = [e for e in events if len(e)]
    formed = np.concatenate([e.kind for e in ev]) == 1
    assert formed.sum() == 1
    vcn = np.concatenate([e.normal_velocity for e in ev])[formed][0]
    assert abs(vcn - v) < 1e-12
    ref = collision.head_on(b, alpha)
    assert bool(pairs.contact[0]) == bool(ref.stuck)
    if not ref.stuck:
        e = (p.velocity[1, 0] - p.velocity[0, 0]) / v
        assert abs(e - float(ref.restitution)) < 0.01 * float(ref.restitution)
    assert integ.counters.collision_particle_substeps > 0
    assert integ.counters.free_particle_steps > 0


def _gas(n, box, speed, seed):
    x = S.random_positions(n, RP, box, seed)
    rng = np.random.default_rng(seed)
    v = rng.normal(0.0, speed, (n, 3))
    return S.ParticleState(x, v, np.zeros((n, 3)))


@pytest.mark.numba
def test_elastic_frictionless_gas_conserves_energy_and_momentum():
    m = _model(alpha=0.0, kind="elastic", friction=0.0)
    integ = I.DEMIntegrator(m, None, box=0.4, v_max=2.0)
    p = _gas(250, 0.4, 0.3, seed=1)
    ke0 = 0.5 * np.sum(p.velocity**2)
    mom0 = p.velocity.sum(axis=0)
    _, events = _run(integ, p, 10)
    n_coll = sum(int(np.sum(e.kind == 1)) for e in events)
    assert n_coll >= 5  # collisions happened
    assert abs(0.5 * np.sum(p.velocity**2) / ke0 - 1.0) < 1e-4
    assert np.max(np.abs(p.velocity.sum(axis=0) - mom0)) < 1e-12
    assert np.all((p.position >= 0) & (p.position < 0.4))


@pytest.mark.numba
def test_adhesive_gas_stays_finite_and_logs_pairs_in_order():
    m = _model(alpha=0.2, gamma=2.0, lub=True)
    integ = I.DEMIntegrator(m, None, box=0.4, v_max=2.0)
    p = _gas(250, 0.4, 0.3, seed=2)
    _pairs, events = _run(integ, p, 10)
    ev_t = np.concatenate([e.time for e in events])
    assert np.all(np.diff(np.concatenate([e.time[e.kind == 1] for e in events])) >= 0)
    assert ev_t.size > 0
    ids = np.concatenate([e.event_id for e in events])
    kinds = np.concatenate([e.kind for e in events])
    assert np.array_equal(ids[kinds == 1], np.arange(np.sum(kinds == 1)))
    assert set(ids[kinds == 2]) <= set(ids[kinds == 1])
    assert np.all(np.isfinite(p.velocity))


def test_ghosts_log_overlaps_without_forces():
    m = _model(kind="ghost", alpha=0.2)
    integ = I.DEMIntegrator(m, None, box=1.0)
    x = np.array([[0.3, 0.5, 0.5], [0.3 + 2 * RP + 1e-3, 0.5, 0.5]])
    p = S.ParticleState(x, np.array([[0.1, 0, 0], [-0.1, 0, 0]]), np.zeros((2, 3)))
    _, events = _run(integ, p, 45)  # 0.041/0.2 = 41 fluid steps to pass through
    kinds = np.concatenate([e.kind for e in events])
    assert list(kinds) == [1, 2]  # pass through each other: overlap begins, then ends
    assert np.array_equal(p.velocity, [[0.1, 0, 0], [-0.1, 0, 0]])  # no force at all
    assert integ.counters.collision_particle_substeps == 0


@pytest.mark.numba
def test_stokes_relaxation_in_frozen_uniform_flow():
    fluid = FluidForceModel(volume_fraction=0.0, saffman=False, magnus=False)
    integ = I.DEMIntegrator(_model(), fluid, box=2 * math.pi)
    n = 8
    field = np.zeros((6, n, n, n))
    field[0] = 0.3
    p = S.ParticleState.at_rest(np.array([[1.0, 2.0, 3.0]]))
    tau = fluid.response_time(80.0)
    steps = 40
    _run(integ, p, steps, field)
    t = steps * integ.dt_fluid
    dt = integ.dt_particle
    exact_discrete = 0.3 * (1 - (1 - dt / tau) ** (steps * integ.n_particle))
    assert abs(p.velocity[0, 0] - exact_discrete) < 1e-12
    assert abs(p.velocity[0, 0] - 0.3 * (1 - math.exp(-t / tau))) < 1e-4


def test_error_stops():
    m = _model(alpha=0.0, kind="elastic", friction=0.0)
    integ = I.DEMIntegrator(m, None, box=1.0, dt_collision=2.5e-4 / 2, v_max=5.0)
    x = np.array([[0.3, 0.5, 0.5], [0.3 + 2 * RP + 1e-4, 0.5, 0.5]])
    p = S.ParticleState(x, np.array([[2.0, 0, 0], [-2.0, 0, 0]]), np.zeros((2, 3)))
    with pytest.raises(I.IntegrationError, match="too coarsely"):
        _run(integ, p, 1)
    p = S.ParticleState(x, np.array([[np.nan, 0, 0], [0, 0, 0]]), np.zeros((2, 3)))
    with pytest.raises(I.IntegrationError, match="NaN"):
        _run(I.DEMIntegrator(m, None, box=1.0), p, 1)
    with pytest.raises(ValueError, match="bond oscillation"):
        I.DEMIntegrator(_model(gamma=1.0), None, box=1.0, dt_collision=2.5e-4)
    with pytest.raises(ValueError, match="integer"):
        I.DEMIntegrator(m, None, dt_particle=3e-4)


def test_kernels_specialised_per_switch_set():
    a = I.make_fluid_step_kernel(C.KIND_JKR, True, True, True, True)
    b = I.make_fluid_step_kernel(C.KIND_JKR, False, True, True, True)
    c = I.make_fluid_step_kernel(C.KIND_GHOST, False, True, False, False)
    assert a is I.make_fluid_step_kernel(C.KIND_JKR, True, True, True, True)
    assert a is not b and b is not c


@pytest.mark.numba
def test_interpolating_once_per_fluid_step_with_gradient_is_close(rng):
    # a smooth random field on 16³ (modes |k| ≤ 2); particles with slip; 4 fluid steps
    n = 16
    g = np.arange(n) * 2 * math.pi / n
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    field = np.zeros((6, n, n, n))
    for c in range(6):
        for _ in range(3):
            k = rng.integers(-2, 3, 3)
            field[c] += 0.2 * np.cos(k[0] * X + k[1] * Y + k[2] * Z + rng.uniform(0, 6.3))
    fluid = FluidForceModel()
    x = S.random_positions(50, RP, 2 * math.pi, seed=4)
    v = rng.normal(0.0, 0.3, (50, 3))
    out = {}
    for every in (1, 20):
        integ = I.DEMIntegrator(_model(), fluid, interpolate_every=every)
        p = S.ParticleState(x.copy(), v.copy(), np.zeros((50, 3)))
        _run(integ, p, 4, field)
        out[every] = p.velocity
    # the velocity change over 0.02 T0 is ~1e-2; the Taylor error is far below it
    assert np.max(np.abs(out[20] - out[1])) < 1e-6
    assert np.max(np.abs(out[20] - v)) > 1e-3


@pytest.mark.numba
def test_result_does_not_depend_on_the_thread_count(rng):
    # the per-particle loops run in one chunk per thread; 1200 adhesive particles in a
    # smooth frozen flow, with collisions, give bit-identical states and events
    n = 16
    g = np.arange(n) * 2 * math.pi / n  # field values on the nodes (any box)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    field = np.zeros((6, n, n, n))
    for c in range(6):
        field[c] = 0.3 * np.sin((c + 1) * X + Y) * np.cos(Z - c)
    box = 0.6  # volume fraction 2 %: tens of collisions in 3 fluid steps
    x = S.random_positions(1200, RP, box, seed=3)
    v = rng.normal(0.0, 0.5, (1200, 3))
    out = []
    for threads in (1, 2):
        integ = I.DEMIntegrator(
            _model(gamma=3.0), FluidForceModel(), box=box, interpolate_every=20, threads=threads
        )
        p = S.ParticleState(x.copy(), v.copy(), np.zeros((1200, 3)))
        _pairs, events = _run(integ, p, 3, field)
        out.append((p.position, p.velocity, p.angular_velocity, events))
    assert sum(len(e) for e in out[0][3]) > 0
    for a, b in zip(out[0][:3], out[1][:3], strict=True):
        assert np.array_equal(a, b)
    for ea, eb in zip(out[0][3], out[1][3], strict=True):
        assert np.array_equal(ea.time, eb.time) and np.array_equal(ea.i, eb.i)
    with pytest.raises(ValueError, match="threads"):
        I.DEMIntegrator(_model(), None, threads=0)


def test_parallel_pair_halves_conserve_momentum_and_ignore_threads(rng):
    # 1200 bonded doublets (≥ PARALLEL_PAIRS): the pair laws run in two halves; without fluid
    # the total momentum is conserved to round-off and the thread count changes nothing.
    # Not a `numba`-marked test: it is about the compiled threads, and takes minutes uncompiled
    m = _model(gamma=3.0)
    n_pairs = 1200
    assert n_pairs >= soft_kernel.PARALLEL_PAIRS
    box = 2 * math.pi
    centres = S.random_positions(n_pairs, 3 * RP, box, seed=6)
    u = rng.normal(size=(n_pairs, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    d = 2 * RP - 0.5 * m.critical_overlap  # in contact, near equilibrium
    x = np.vstack([centres - 0.5 * d * u, centres + 0.5 * d * u]) % box
    v = rng.normal(0.0, 0.05, x.shape)
    out = []
    for threads in (1, 2):
        integ = I.DEMIntegrator(m, None, threads=threads)
        p = S.ParticleState(x.copy(), v.copy(), np.zeros_like(x))
        pairs, _events = _run(integ, p, 2)
        assert int(pairs.contact.sum()) == n_pairs
        out.append(p)
    assert np.array_equal(out[0].position, out[1].position)
    assert np.array_equal(out[0].velocity, out[1].velocity)
    np.testing.assert_allclose(out[0].velocity.sum(axis=0), v.sum(axis=0), atol=1e-12)


def _reference_free_flights(integ, p, field, force_avg):
    # plain step-by-step loop of the free flight (step opening of every particle, then commit)
    from dnsdem.dem.particle_step import commit_flight, step_opening, step_setup
    from dnsdem.interpolation import KERNELS, cell_order

    code, sup = KERNELS[integ.kernel]
    h = integ.box / field.shape[1]
    order = cell_order(p.position, h, field.shape[1])
    fluid = (field, h, code, sup, order, integ.interpolate_every, 0)
    x, v, w = p.position, p.velocity, p.angular_velocity
    taylor, buf, inv_m, inv_i, _ = step_setup(
        x, integ.interpolate_every, integ.contact.mass, integ.contact.moment_of_inertia, 1
    )
    n = x.shape[0]
    for s in range(integ.n_particle):
        fresh = s % integ.interpolate_every == 0
        step_opening(
            0, n, fluid, True, True, True, taylor, fresh, integ._pf, x, v, w, buf, integ.box,
            integ.dt_particle, integ.n_particle, inv_m, inv_i, force_avg,
        )  # fmt: skip
        for q in range(n):
            commit_flight(q, buf[3], buf[4], buf[5], x, v, w, integ.box)


def _dilute_in_smooth_flow(rng, smooth_flow):
    # 40 particles far apart (no pair in the neighbour list) with random velocities
    x = S.random_positions(40, RP, 2 * math.pi, seed=8, gap=0.3)
    return smooth_flow(8), x, rng.normal(0.0, 0.3, (40, 3))


@pytest.mark.parametrize("every", [1, 5, 20])
def test_particles_without_neighbours_take_the_fluid_step_at_once_bit_identically(
    rng, every, smooth_flow
):
    # dilute particles (no pair in the neighbour list) in a smooth frozen flow: the compiled
    # kernel runs each one's n_p steps back to back; the step-by-step loop must agree exactly
    field, x, v = _dilute_in_smooth_flow(rng, smooth_flow)
    integ = I.DEMIntegrator(_model(), FluidForceModel(), interpolate_every=every)
    p = S.ParticleState(x.copy(), v.copy(), np.zeros((40, 3)))
    ref = p.copy()
    fa, fa_ref = np.zeros((40, 3)), np.zeros((40, 3))
    pairs = integ.pairs(p)
    assert len(pairs.i) == 0
    integ.fluid_step(p, pairs, field, 0.0, fa)
    _reference_free_flights(integ, ref, field, fa_ref)
    for a, b in ((p.position, ref.position), (p.velocity, ref.velocity),
                 (p.angular_velocity, ref.angular_velocity), (fa, fa_ref)):  # fmt: skip
        assert np.array_equal(a, b)
    assert np.max(np.abs(p.velocity - v)) > 1e-4  # the flow acted
    c = integ.counters
    assert c.isolated_particle_steps == c.particle_steps == c.free_particle_steps == 40 * 20


@pytest.mark.parametrize("every", [5, 20])
def test_listed_particles_between_interpolations_in_index_order_bit_identically(
    rng, every, smooth_flow
):
    # 20 close pairs (gap 0.3 r_p, common velocity: listed, never flagged) and 10 lone
    # particles: the kernel steps the listed ones together, visiting them in index order
    # between interpolations; the plain loop in cell order must agree exactly
    centres = S.random_positions(30, 2 * RP, 2 * math.pi, seed=9, gap=0.4)
    u = rng.normal(size=(20, 3))
    u *= 1.15 * RP / np.linalg.norm(u, axis=1)[:, None]
    x = np.vstack([centres[:20] - u, centres[:20] + u, centres[20:]]) % (2 * math.pi)
    v = np.tile(rng.normal(0.0, 0.3, (20, 3)), (2, 1))
    v = np.vstack([v, rng.normal(0.0, 0.3, (10, 3))])
    field = smooth_flow(8)
    integ = I.DEMIntegrator(_model(), FluidForceModel(), interpolate_every=every)
    p = S.ParticleState(x.copy(), v.copy(), np.zeros((50, 3)))
    ref = p.copy()
    fa, fa_ref = np.zeros((50, 3)), np.zeros((50, 3))
    pairs = integ.pairs(p)
    assert len(pairs.i) >= 20
    integ.fluid_step(p, pairs, field, 0.0, fa)
    _reference_free_flights(integ, ref, field, fa_ref)
    for a, b in ((p.position, ref.position), (p.velocity, ref.velocity),
                 (p.angular_velocity, ref.angular_velocity), (fa, fa_ref)):  # fmt: skip
        assert np.array_equal(a, b)
    c = integ.counters
    assert c.collision_particle_substeps == 0 and c.isolated_particle_steps <= 10 * 20


def _uniform_flow(n, u):
    field = np.zeros((6, n, n, n))
    for c in range(3):
        field[c] = u[c]
    return field


@pytest.mark.numba
def test_exact_isolated_flight_is_the_linear_drag_solution(rng):
    # a uniform flow, no vorticity, no crowding (φ = 0, f = 1), no lift: dv/dt = b (u − v) with
    # b = 6πμr_p/m has v = u + (v0 − u)e^(−b dt), X = X0 + u dt + (v0 − u)(1 − e^(−b dt))/b
    u = np.array([0.3, -0.2, 0.1])
    fluid = FluidForceModel(volume_fraction=0.0, saffman=False, magnus=False)
    n_p = 40
    x = S.random_positions(30, RP, 2 * math.pi, seed=3, gap=0.4)
    v = rng.normal(0.0, 0.5, (30, 3))
    w = rng.normal(0.0, 2.0, (30, 3))
    integ = I.DEMIntegrator(_model(), fluid, interpolate_every=20, isolated_flight="exact")
    p = S.ParticleState(x.copy(), v.copy(), w.copy())
    fa = np.zeros((30, 3))
    integ.fluid_step(p, integ.pairs(p), _uniform_flow(8, u), 0.0, fa)
    m, inertia = integ.contact.mass, integ.contact.moment_of_inertia
    b = 6 * math.pi * fluid.viscosity * RP / m
    dt = integ.dt_fluid
    e = math.exp(-b * dt)
    v_exact = u + (v - u) * e
    x_exact = (x + u * dt + (v - u) * (1 - e) / b) % (2 * math.pi)
    np.testing.assert_allclose(p.velocity, v_exact, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(p.position, x_exact, rtol=1e-12, atol=1e-14)
    # rotation relaxes to half the vorticity (zero): Ω = Ω0 exp(−πμd³ dt / I)
    br = math.pi * fluid.viscosity * (2 * RP) ** 3 / inertia
    np.testing.assert_allclose(p.angular_velocity, w * math.exp(-br * dt), rtol=1e-12)
    # the fluid gets the particles' whole momentum change, as the mean force of the step
    np.testing.assert_allclose(fa * dt, m * (p.velocity - v), rtol=1e-10, atol=1e-18)
    assert n_p and integ.counters.isolated_particle_steps == 30 * integ.n_particle


@pytest.mark.numba
@pytest.mark.parametrize("every", [1, 20])
def test_exact_isolated_flight_follows_the_substeps_in_a_sheared_flow(rng, every, smooth_flow):
    # a smooth frozen flow with vorticity and lift: one exact step against n_p = 20 particle
    # steps; their difference is far below the distance travelled
    field, x, v = _dilute_in_smooth_flow(rng, smooth_flow)
    out = {}
    for mode in ("substeps", "exact"):
        integ = I.DEMIntegrator(
            _model(), FluidForceModel(), interpolate_every=every, isolated_flight=mode
        )
        p = S.ParticleState(x.copy(), v.copy(), np.zeros((40, 3)))
        fa = np.zeros((40, 3))
        integ.fluid_step(p, integ.pairs(p), field, 0.0, fa)
        out[mode] = (p, fa)
    sub, exact = out["substeps"][0], out["exact"][0]
    moved = np.linalg.norm(sub.position - x, axis=1)
    gap = np.linalg.norm(exact.position - sub.position, axis=1)
    assert np.all(gap < 1e-3 * moved)
    dv = np.linalg.norm(sub.velocity - v, axis=1)
    assert np.all(np.linalg.norm(exact.velocity - sub.velocity, axis=1) < 0.05 * dv)
    np.testing.assert_allclose(out["exact"][1], out["substeps"][1], rtol=0.05, atol=1e-3)


def test_isolated_flight_choice_is_checked():
    with pytest.raises(ValueError, match="isolated_flight"):
        I.DEMIntegrator(_model(), FluidForceModel(), isolated_flight="leapfrog")
