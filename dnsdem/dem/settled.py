"""Settled agglomerates of soft contacts crossing a fluid step as rigid bodies
(``[numerics] settled_agglomerates = "rigid"``; ``docs/dem-models.md``, time stepping).

With soft contacts (JKR) a bonded agglomerate is sub-stepped at dt_C for as long as it lives,
although between impacts its members move, to a small fraction of their speed, as one rigid
body: its bonds hold their equilibrium overlaps, and under a rigid motion the relative surface
velocities of its contacts vanish, so the sliding, rolling and twisting springs of the contact
laws (:mod:`dnsdem.dem.contact_laws`, lab-frame springs) keep their values. Such an agglomerate
may cross the fluid step in one step of :func:`dnsdem.dem.rigid.body_exact_flight` (exact for
linear drag under the step's frozen fluid velocity) when

1. it is free: no unbonded listed pair of its members can touch within the fluid step
   (:func:`dnsdem.dem.rigid.blocked_bodies`), so nothing can hit it before the next neighbour
   list;
2. it is settled: every member moves with the body's rigid motion to within ``settle_speed``
   s [U0], |v_q − V − Ω × r_q| < s and r_p |w_q − Ω| < s (:func:`rigid_deviation`), and its
   bonds hold their balance: the net elastic contact force F_q and torque τ_q on each member
   (:func:`spring_imbalance`) would change its velocity by less than s within the fluid step,
   |F_q| dt_F/m < s and r_p |τ_q| dt_F/I < s (:func:`load_deviation`). The velocities alone
   would also pass a pair caught at a turning point of its contact, at the deepest compression
   of an impact or in the slow end of a rebound with the neck stretched, and crossing the step
   rigidly would freeze it there;
3. the fluid step is not a soft one: every ``soft_every``-th fluid step (counted from t = 0)
   every agglomerate is sub-stepped with its contact laws, so that its bonds take up the
   fluid load of the moment; a bond loaded past its strength then breaks, a member that rolls
   keeps the body unsettled, and it stays soft until it is at rest again.

A body that crosses the step rigidly keeps its contact histories, records no event, feels no
lubrication (its unbonded pairs keep their distances) and ends the step in the rigid motion of
its V and Ω, from which the contact laws resume on its next soft step. Its members' mean fluid
forces enter the two-way coupling as those of any rigid body.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from dnsdem.dem.contact_laws import spring_loads
from dnsdem.dem.neighbors import separation
from dnsdem.dem.rigid import (
    B_EXTENT,
    B_INERTIA,
    B_L,
    B_V,
    N_BODY,
    blocked_bodies,
    bodies_from_bonds,
    body_moments,
    free_body_exact_flights,
    gather_bodies,
    solve_inertia,
    split_free_bodies,
)
from smolagg._jit import JIT, LOOP

__all__ = [
    "block_unsettled",
    "is_soft_step",
    "load_deviation",
    "rigid_deviation",
    "settled_flights",
    "spring_imbalance",
]


@numba.extending.register_jitable(**LOOP)
def rigid_deviation(idx, rel, b, v, w, radius):
    """The largest departure [U0] of the members ``idx`` from the rigid motion of their body
    ``b`` (from :func:`dnsdem.dem.rigid.body_moments`, offsets r_q in ``rel``):
    max_q max(|v_q − V − Ω × r_q|, r_p |w_q − Ω|) with Ω = I⁻¹L; zero for a rigid state.
    ``radius``: r_p [L0]."""
    ox, oy, oz = solve_inertia(b[B_INERTIA : B_INERTIA + 6], b[B_L], b[B_L + 1], b[B_L + 2])
    worst = 0.0
    for a in range(idx.shape[0]):
        q = idx[a]
        rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
        dx = v[q, 0] - b[B_V] - (oy * rz - oz * ry)
        dy = v[q, 1] - b[B_V + 1] - (oz * rx - ox * rz)
        dz = v[q, 2] - b[B_V + 2] - (ox * ry - oy * rx)
        dv = math.sqrt(dx * dx + dy * dy + dz * dz)
        ex, ey, ez = w[q, 0] - ox, w[q, 1] - oy, w[q, 2] - oz
        dw = radius * math.sqrt(ex * ex + ey * ey + ez * ez)
        worst = max(worst, max(dv, dw))
    return worst


@numba.extending.register_jitable
def spring_imbalance(pi, pj, contact, hist, kind, pc, x, box, loads):
    """Sum the elastic loads of every bonded pair (:func:`dnsdem.dem.contact_laws.spring_loads`)
    on its two particles: ``loads`` (n, 6) gets each particle's net contact force [M0 L0/T0²]
    and torque [M0 L0²/T0²] at the stored contact state (zeroed first)."""
    loads[:, :] = 0.0
    out = np.empty(9)
    for k in range(pi.shape[0]):
        if contact[k] == 0:
            continue
        i, j = pi[k], pj[k]
        dx, dy, dz = separation(x, i, j, box)
        spring_loads(kind, pc, hist, k, dx, dy, dz, out)
        for c in range(3):
            loads[i, c] += out[c]
            loads[j, c] -= out[c]
            loads[i, 3 + c] += out[3 + c]
            loads[j, 3 + c] += out[6 + c]


@numba.extending.register_jitable(**LOOP)
def load_deviation(idx, loads, mass, ip, radius, dt):
    """The largest change [U0] of a member's velocity (or r_p × spin) that its net contact
    force (torque) in ``loads`` (:func:`spring_imbalance`) would make within dt [T0]:
    max_q max(|F_q| dt/m, r_p |τ_q| dt/I); zero for an agglomerate whose bonds hold their
    equilibrium. ``mass`` m, ``ip`` I of one particle; ``radius`` r_p [L0]."""
    worst = 0.0
    for a in range(idx.shape[0]):
        q = idx[a]
        f = math.sqrt(loads[q, 0] ** 2 + loads[q, 1] ** 2 + loads[q, 2] ** 2)
        t = math.sqrt(loads[q, 3] ** 2 + loads[q, 4] ** 2 + loads[q, 5] ** 2)
        worst = max(worst, max(f * dt / mass, radius * t * dt / ip))
    return worst


@numba.extending.register_jitable
def block_unsettled(
    blocked, root, nxt, size, x, v, w, mass, ip, box, radius, settle_speed, loads, dt
):
    """Flag (at its root, in ``blocked``) every agglomerate not yet blocked whose
    :func:`rigid_deviation` is not below ``settle_speed`` [U0], whose bonds are out of balance
    (:func:`load_deviation` over the fluid step dt [T0], from ``loads`` of
    :func:`spring_imbalance`, not below ``settle_speed``) or whose extent reaches half the box
    (the periodic unwrapping of a body needs less). Returns the number of bodies checked."""
    n = root.shape[0]
    members = np.empty(n, np.int64)
    start = np.empty(n // 2 + 1, np.int64)
    n_bodies, _ = gather_bodies(root, size, nxt, blocked, members, start)
    rel = np.empty((n, 3))
    row = np.empty(N_BODY)
    half = 0.5 * box
    for bb in range(n_bodies):
        idx = members[start[bb] : start[bb + 1]]
        body_moments(idx, x, v, w, mass, ip, box, rel, row)
        if (
            not (row[B_EXTENT] < half)
            or not (rigid_deviation(idx, rel, row, v, w, radius) < settle_speed)
            or not (load_deviation(idx, loads, mass, ip, radius, dt) < settle_speed)
        ):
            blocked[idx[0]] = True  # members ascend: the first is the root
    return n_bodies


@numba.extending.register_jitable(**LOOP)
def is_soft_step(t0, dt_fluid, soft_every):
    """Whether the fluid step starting at t0 [T0] sub-steps every agglomerate: its index
    round(t0/dt_F) is a multiple of ``soft_every`` (≥ 1)."""
    return round(t0 / dt_fluid) % soft_every == 0


@numba.njit(parallel=True, **JIT)
def settled_flights(
    pi, pj, contact, hist, kind, pc, fluid_rest, rest, fluid_on, saffman, magnus, taylor, pf, x,
    v, w, buf, box, dt, force_avg, mass, inertia, radius, settle_speed, counters, n_p, n_threads,
):  # fmt: skip  # pragma: no cover - compiled
    """The free and settled agglomerates (module docstring) across the fluid step dt [T0] in
    one exact rigid step each, bodies in parallel chunks. ``hist``, ``kind``, ``pc``: the pair
    histories, contact kind and packed contact coefficients (for the bonds' balance);
    ``fluid_rest``, ``rest``: the particles with listed pairs (from
    :func:`dnsdem.dem.particle_step.isolated_flights`).
    Counts their members' particle steps and the bodies' agglomerate steps (n_p each).

    Returns (``fluid_rest`` and ``rest`` without the members moved, a (n,) mask of them).
    """
    n = x.shape[0]
    root = np.empty(n, np.int64)
    nxt = np.empty(n, np.int64)
    size = np.empty(n, np.int64)
    bodies_from_bonds(pi, pj, contact, n, root, nxt, size)
    blocked = blocked_bodies(pi, pj, contact, x, root, box, 2.0 * radius)
    loads = np.empty((n, 6))
    spring_imbalance(pi, pj, contact, hist, kind, pc, x, box, loads)
    block_unsettled(
        blocked, root, nxt, size, x, v, w, mass, inertia, box, radius, settle_speed, loads, dt
    )
    fluid_free, fstart, fluid_rest, rest = split_free_bodies(
        blocked, root, nxt, size, fluid_rest, rest
    )
    nfb = fstart.shape[0] - 1
    rel = np.zeros((n, 3))
    fch = max(1, min(n_threads, nfb // 64))
    for ch in numba.prange(fch):
        # no extent error: bodies from half the box on were blocked
        free_body_exact_flights(
            ch * nfb // fch, (ch + 1) * nfb // fch, fstart, fluid_free, fluid_on, saffman,
            magnus, taylor, pf, x, v, w, buf, box, dt, force_avg, mass, inertia, rel,
        )  # fmt: skip
    moved = np.zeros(n, np.bool_)
    members = fluid_free[4]
    for a in range(fstart[nfb]):
        moved[members[a]] = True
    counters[0] += fstart[nfb] * n_p
    counters[4] += nfb * n_p
    return fluid_rest, rest, moved
