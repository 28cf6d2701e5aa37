"""Multiple-time-step particle integrator (seed Sec. II.A.3; ``dnsdem-models.md`` §5).

One call of :meth:`DEMIntegrator.fluid_step` advances the particles over one fluid step dt_F
with the fluid velocity and vorticity frozen on the grid (§2.3):

1. the neighbour list (pairs closer than r_s) is rebuilt and the contact histories carried over;
2. each of the dt_F/dt_p particle steps integrates every particle with the fluid force only
   (u, ω interpolated at the step start with the regularised δ kernel, visiting particles in
   grid-cell order; symplectic Euler: v, Ω from the forces at the start, then X);
3. particles that meet a neighbour within the step — a listed pair with surface gap below
   ``flag_gap`` (default h_cut = 0.01 r_p, the lubrication zone) at the start or the end of the
   trial step, or an active contact — are rolled back to the start of the step, together with
   their interacting group, and re-integrated over the same interval with dt_C (dt_p/dt_C
   sub-steps) with contact, lubrication and fluid forces — the fluid force linearised about
   the step start (the drag −3πμd_p f(v − u) and rotational drag follow the sub-step v, Ω; u, ω,
   f and the lift forces are held at their step-start values; τ_p ≥ 0.2 ≫ dt_p);
4. the fluid force on the particles is averaged over the particle steps, for spreading (f_P).

The compiled kernel is specialised on the scene's physics switches (contact kind, lubrication,
lift forces, fluid on/off) by a closure factory, so disabled physics is compiled away. The run
stops with :class:`IntegrationError` on a NaN, on a collision resolved by fewer than
``min_contact_steps`` collision steps (Hertz estimate t_c(v_cn)/dt_C), or on an event-buffer
overflow. For ``"ghost"`` particles there are no contact forces and no roll-back: overlaps are
detected at the particle-step resolution.

``"hit-and-stick"`` has its own kernel (:func:`make_rigid_step_kernel`) that resolves no
contact mechanics: bonded particles (contact flag set; the components of the bond graph) move
as rigid agglomerates under the sum of their members' fluid forces and torques
(:mod:`dnsdem.dem.rigid`); after each particle step the listed unbonded pairs that overlap bond
in pair-list order, and two different bodies are moved to touching and merged conserving
momentum and angular momentum. No dt_C sub-steps, roll-back, contact forces, breaks or
lubrication. The bodies are rebuilt from the contact flags at every call, and member lists are
kept in ascending index order, so a run does not depend on where it was checkpointed. The run
stops with :class:`IntegrationError` if an agglomerate's extent reaches half the box.
"""

from __future__ import annotations

import functools
import hashlib
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from dnsdem.dem import contact as C
from dnsdem.dem import rigid as R
from dnsdem.dem.fluid_forces import FluidForceModel, particle_fluid_force
from dnsdem.dem.neighbors import minimum_image, pair_list
from dnsdem.dem.state import H_EVENT, H_T_START, H_VCN, PairTable, ParticleState
from dnsdem.interpolation import KERNELS, cell_order, interpolate_chunk
from smolagg._checks import choice, positive

__all__ = [
    "DEMIntegrator",
    "EventBatch",
    "IntegrationError",
    "StepCounters",
    "make_fluid_step_kernel",
]

_ERR_OK, _ERR_NAN, _ERR_COARSE, _ERR_OVERFLOW, _ERR_EXTENT = 0, 1, 2, 3, 4
_ERR_TEXT = {
    _ERR_NAN: "a particle velocity or position became NaN/inf",
    _ERR_COARSE: "a collision is resolved too coarsely by dt_C",
    _ERR_OVERFLOW: "the event buffer overflowed",
    _ERR_EXTENT: "a rigid agglomerate spans half the periodic box or more (its members cannot "
    "be unwrapped by minimum image); use a larger box",
}


class IntegrationError(RuntimeError):
    """The particle integration cannot continue (NaN, contact too coarse, overflow)."""


@dataclass(frozen=True)
class EventBatch:
    """Contact events of one fluid step, in time order.

    Attributes
    ----------
    time : event time [T0] (start of the collision step in which it happened)
    i, j : the pair (i < j); kind : 1 formation, 2 break
    normal_velocity : δ̇ at formation [U0] (NaN for breaks)
    event_id : id of the formation event (a break carries the id of its contact's formation)
    """

    time: np.ndarray
    i: np.ndarray
    j: np.ndarray
    kind: np.ndarray
    normal_velocity: np.ndarray
    event_id: np.ndarray

    def __len__(self) -> int:
        return len(self.time)


@dataclass
class StepCounters:
    """Work counters accumulated over the run (for the benchmark and the progress bar)."""

    particle_steps: int = 0
    free_particle_steps: int = 0
    collision_particle_substeps: int = 0
    collision_pair_substeps: int = 0
    agglomerate_steps: int = 0
    formations: int = 0
    breaks: int = 0
    wall_kernel: float = 0.0
    wall_neighbors: float = 0.0


def dependency_key(*modules: str) -> int:
    """Hash of the source files of the modules a cached kernel inlines (numba's cache tracks
    only the kernel's own file; the key, captured in the kernel's closure, is part of numba's
    cache index, so an edit of any dependency forces a recompilation)."""
    h = hashlib.sha256()
    for name in modules:
        h.update(Path(sys.modules[name].__file__).read_bytes())
    return int.from_bytes(h.digest()[:7], "little")


#: From this many pairs in contact or lubrication range, the collision sub-steps evaluate the
#: pair laws in two fixed halves in parallel (``make_fluid_step_kernel``).
PARALLEL_PAIRS = 1024

KERNEL_DEPENDENCIES = (
    "dnsdem.dem.integrator",
    "dnsdem.dem.contact",
    "dnsdem.dem.fluid_forces",
    "dnsdem.dem.neighbors",
    "dnsdem.dem.rigid",
    "dnsdem.dem.state",
    "dnsdem.interpolation",
    "smolagg.jkr",
)


@numba.extending.register_jitable
def _particle_fluid_force(
    q, fluid_on, saffman, magnus, taylor, fresh, pf, x, v, w, uo, grad, x_ref, u_ref, box, ff, fm
):
    # fluid force ff[q] and torque fm[q] on particle q at the step start (u, ω fresh from the
    # interpolation, or by the first-order Taylor expansion about X_ref); returns the crowding
    # factor (1 without fluid)
    if taylor and fresh:
        for c in range(3):
            x_ref[q, c] = x[q, c]
            u_ref[q, c] = uo[q, c]
    elif taylor and fluid_on:
        # u(X) = u(X_ref) + ∇u·(X − X_ref) between interpolations; ω held
        ex = minimum_image(x[q, 0] - x_ref[q, 0], box)
        ey = minimum_image(x[q, 1] - x_ref[q, 1], box)
        ez = minimum_image(x[q, 2] - x_ref[q, 2], box)
        for c in range(3):
            uo[q, c] = (
                u_ref[q, c]
                + grad[q, 3 * c] * ex
                + grad[q, 3 * c + 1] * ey
                + grad[q, 3 * c + 2] * ez
            )
    ff[q, 0] = 0.0
    ff[q, 1] = 0.0
    ff[q, 2] = 0.0
    fm[q, 0] = 0.0
    fm[q, 1] = 0.0
    fm[q, 2] = 0.0
    fcrowd = 1.0
    if fluid_on:
        fcrowd = particle_fluid_force(pf, saffman, magnus, v, w, uo, q, ff, fm)
    return fcrowd


@numba.extending.register_jitable
def _free_flight(q, dt_p, inv_m, inv_i, n_p, ff, fm, x, v, w, xt, vt, wt, force_avg):
    # symplectic Euler trial step of particle q; the fluid force enters the step average
    for c in range(3):
        force_avg[q, c] += ff[q, c] / n_p
        vt[q, c] = v[q, c] + dt_p * ff[q, c] * inv_m
        wt[q, c] = w[q, c] + dt_p * fm[q, c] * inv_i
        xt[q, c] = x[q, c] + dt_p * vt[q, c]


@functools.cache
def make_fluid_step_kernel(kind: int, lub: bool, fluid_on: bool, saffman: bool, magnus: bool):
    """Compile the fluid-step kernel for one combination of physics switches.

    ``kind`` is a :data:`dnsdem.dem.contact.KINDS` code; the switches are closure constants, so
    numba removes the disabled branches. Returns the compiled function (cached per process).
    """
    if kind == C.KIND_STICK:
        return make_rigid_step_kernel(fluid_on, saffman, magnus)
    ghost = kind == C.KIND_GHOST
    dep_key = dependency_key(*KERNEL_DEPENDENCIES)

    @numba.njit(nogil=True, fastmath=False, cache=True, parallel=True)
    def kernel(  # pragma: no cover - compiled
        x,
        v,
        w,
        field,
        h,
        kcode,
        ksup,
        pi,
        pj,
        contact,
        hist,
        pc,
        pf,
        mass,
        inertia,
        box,
        order,
        interp_every,
        dt_p,
        n_p,
        n_sub,
        t0,
        flag_gap,
        min_steps,
        next_id,
        ev_t,
        ev_i,
        ev_j,
        ev_k,
        ev_v,
        ev_id,
        force_avg,
        counters,
        n_threads,
    ):
        if dep_key < 0:  # never: ties the cached kernel to its dependencies' sources
            return 0, 9, next_id
        n = x.shape[0]
        m = pi.shape[0]
        dt_c = dt_p / n_sub
        uo = np.zeros((n, 6))
        ff = np.zeros((n, 3))
        fm = np.zeros((n, 3))
        xt = np.empty((n, 3))
        vt = np.empty((n, 3))
        wt = np.empty((n, 3))
        flag = np.zeros(n, np.bool_)
        active = np.zeros(m, np.bool_)
        members = np.empty(n, np.int64)
        dummy_f = np.zeros((n, 3))
        act = np.empty(m, np.int64)
        cdrag = np.zeros(n)
        # compact copies of an interacting group (see _gather_group)
        lidx = np.empty(n, np.int64)
        xl = np.empty((n, 3))
        vl = np.empty((n, 3))
        wl = np.empty((n, 3))
        v0l = np.empty((n, 3))
        w0l = np.empty((n, 3))
        ffl = np.empty((n, 3))
        fml = np.empty((n, 3))
        cfl = np.empty((n, 3))
        ctl = np.empty((n, 3))
        cf2 = np.empty((n, 3))
        ct2 = np.empty((n, 3))
        evl = np.zeros(m, np.int64)
        cdl = np.empty(n)
        li = np.empty(m, np.int64)
        lj = np.empty(m, np.int64)
        cl = np.empty(m, contact.dtype)
        hl = np.empty((m, hist.shape[1]))
        taylor = interp_every > 1
        grad = np.zeros((n, 9)) if taylor else np.zeros((1, 9))
        x_ref = np.zeros((n, 3)) if taylor else np.zeros((1, 3))
        u_ref = np.zeros((n, 3)) if taylor else np.zeros((1, 3))
        crot = math.pi * pf[1] * 8.0 * pf[0] ** 3  # πμd³ of the rotational drag
        nev = 0
        err = 0
        rp = pc[C.PRM_RADIUS]
        inv_m = 1.0 / mass
        inv_i = 1.0 / inertia
        mij = pc[C.PRM_MIJ]
        rr = pc[C.PRM_R]
        eij = pc[C.PRM_EIJ]
        cap = ev_t.shape[0]
        # particle loops run in chunks over the threads; every particle's update is
        # independent of the others, so the result does not depend on the thread count
        nchunk = max(1, min(n_threads, n // 512))
        for s in range(n_p):
            t = t0 + s * dt_p
            # --- free flight of every particle -------------------------------------------------
            fresh = fluid_on and s % interp_every == 0
            if fresh:
                for ch in numba.prange(nchunk):
                    interpolate_chunk(
                        field,
                        x,
                        order,
                        ch * n // nchunk,
                        (ch + 1) * n // nchunk,
                        h,
                        kcode,
                        ksup,
                        uo,
                        grad,
                        taylor,
                    )
            for ch in numba.prange(nchunk):
                for q in range(ch * n // nchunk, (ch + 1) * n // nchunk):
                    fcrowd = _particle_fluid_force(
                        q, fluid_on, saffman, magnus, taylor, fresh, pf, x, v, w, uo, grad,
                        x_ref, u_ref, box, ff, fm,
                    )  # fmt: skip
                    if fluid_on:
                        cdrag[q] = 6.0 * math.pi * pf[1] * pf[0] * fcrowd  # 3πμd f
                    _free_flight(q, dt_p, inv_m, inv_i, n_p, ff, fm, x, v, w, xt, vt, wt, force_avg)
                    flag[q] = False
            # --- who meets whom within the step -------------------------------------------------
            n_active = 0
            for k in range(m):
                i = pi[k]
                j = pj[k]
                if ghost:
                    dx = minimum_image(xt[j, 0] - xt[i, 0], box)
                    dy = minimum_image(xt[j, 1] - xt[i, 1], box)
                    dz = minimum_image(xt[j, 2] - xt[i, 2], box)
                    was = contact[k]
                    ev = C.pair_interaction(
                        kind,
                        False,
                        pc,
                        i,
                        j,
                        dx,
                        dy,
                        dz,
                        vt,
                        wt,
                        contact,
                        hist,
                        k,
                        dt_p,
                        t + dt_p,
                        dummy_f,
                        dummy_f,
                    )
                    if ev != 0:
                        if nev >= cap:
                            err = 3
                            break
                        ev_t[nev] = t + dt_p
                        ev_i[nev] = i
                        ev_j[nev] = j
                        ev_k[nev] = ev
                        if ev == 1:
                            hist[k, H_EVENT] = next_id
                            next_id += 1
                            ev_v[nev] = hist[k, H_VCN]
                        else:
                            ev_v[nev] = math.nan
                        ev_id[nev] = hist[k, H_EVENT]
                        nev += 1
                    if was != 0 or contact[k] != 0:
                        active[k] = False
                    continue
                if contact[k] != 0:
                    active[k] = True
                else:
                    dx0 = minimum_image(x[j, 0] - x[i, 0], box)
                    dy0 = minimum_image(x[j, 1] - x[i, 1], box)
                    dz0 = minimum_image(x[j, 2] - x[i, 2], box)
                    dx1 = minimum_image(xt[j, 0] - xt[i, 0], box)
                    dy1 = minimum_image(xt[j, 1] - xt[i, 1], box)
                    dz1 = minimum_image(xt[j, 2] - xt[i, 2], box)
                    g0 = math.sqrt(dx0 * dx0 + dy0 * dy0 + dz0 * dz0) - 2.0 * rp
                    g1 = math.sqrt(dx1 * dx1 + dy1 * dy1 + dz1 * dz1) - 2.0 * rp
                    active[k] = min(g0, g1) < flag_gap
                if active[k]:
                    flag[i] = True
                    flag[j] = True
                    act[n_active] = k
                    n_active += 1
            if err != 0:
                break
            # --- commit the free flights ---------------------------------------------------------
            nf = 0
            for q in range(n):
                if flag[q]:
                    members[nf] = q
                    nf += 1
                else:
                    for c in range(3):
                        x[q, c] = xt[q, c] % box
                        v[q, c] = vt[q, c]
                        w[q, c] = wt[q, c]
            counters[0] += n
            counters[1] += n - nf
            # --- roll back the interacting groups and re-integrate with dt_C --------------------
            if nf > 0 and not ghost:
                # the sub-steps run on compact copies of the group's particles and pairs: the
                # same arithmetic in the same order, on arrays that stay in cache
                _gather_group(
                    members, nf, act, n_active, pi, pj, x, v, w, ff, fm, cdrag, contact, hist,
                    lidx, xl, vl, wl, v0l, w0l, ffl, fml, cdl, li, lj, cl, hl,
                )  # fmt: skip
                # pairs in two fixed halves on two threads from PARALLEL_PAIRS active pairs:
                # the second half adds into its own force arrays, summed after; the split
                # depends on n_active only, so the result does not depend on the threads
                halves = 2 if n_active >= PARALLEL_PAIRS else 1
                for sub in range(n_sub):
                    ts = t + sub * dt_c
                    for ch in numba.prange(nchunk):
                        for a in range(ch * nf // nchunk, (ch + 1) * nf // nchunk):
                            # fluid force linearised about the step start: the drag follows
                            # the sub-step velocity, lift and u, ω are held (τ_p ≫ dt_p)
                            for c in range(3):
                                cfl[a, c] = ffl[a, c] - cdl[a] * (vl[a, c] - v0l[a, c])
                                ctl[a, c] = fml[a, c] - crot * (wl[a, c] - w0l[a, c])
                                if halves == 2:
                                    cf2[a, c] = 0.0
                                    ct2[a, c] = 0.0
                    for half in numba.prange(halves):
                        fo = cfl if half == 0 else cf2
                        to = ctl if half == 0 else ct2
                        for ka in range(half * n_active // halves, (half + 1) * n_active // halves):
                            i = li[ka]
                            j = lj[ka]
                            dx = minimum_image(xl[j, 0] - xl[i, 0], box)
                            dy = minimum_image(xl[j, 1] - xl[i, 1], box)
                            dz = minimum_image(xl[j, 2] - xl[i, 2], box)
                            evl[ka] = C.pair_interaction(
                                kind,
                                lub,
                                pc,
                                i,
                                j,
                                dx,
                                dy,
                                dz,
                                vl,
                                wl,
                                cl,
                                hl,
                                ka,
                                dt_c,
                                ts,
                                fo,
                                to,
                            )
                    # events in pair order, as a serial loop would log them
                    for ka in range(n_active):
                        ev = evl[ka]
                        if ev != 0:
                            if nev >= cap:
                                err = 3
                                break
                            k = act[ka]
                            ev_t[nev] = ts
                            ev_i[nev] = pi[k]
                            ev_j[nev] = pj[k]
                            ev_k[nev] = ev
                            if ev == 1:
                                hl[ka, H_EVENT] = next_id
                                next_id += 1
                                vcn = hl[ka, H_VCN]
                                ev_v[nev] = vcn
                                if vcn > 0.0:
                                    tc = 2.87 * (mij * mij / (rr * eij * eij * vcn)) ** 0.2
                                    if tc < min_steps * dt_c:
                                        err = 2
                            else:
                                ev_v[nev] = math.nan
                            ev_id[nev] = hl[ka, H_EVENT]
                            nev += 1
                    if err == 3:
                        break
                    for ch in numba.prange(nchunk):
                        for a in range(ch * nf // nchunk, (ch + 1) * nf // nchunk):
                            for c in range(3):
                                if halves == 2:
                                    cfl[a, c] += cf2[a, c]
                                    ctl[a, c] += ct2[a, c]
                                vl[a, c] += dt_c * cfl[a, c] * inv_m
                                wl[a, c] += dt_c * ctl[a, c] * inv_i
                                xl[a, c] += dt_c * vl[a, c]
                    counters[2] += nf
                    counters[3] += n_active
                _scatter_group(members, nf, act, n_active, x, v, w, contact, hist, box,
                               xl, vl, wl, cl, hl)  # fmt: skip
            # --- sanity ---------------------------------------------------------------------
            for a in range(nf):
                q = members[a]
                if not (math.isfinite(v[q, 0]) and math.isfinite(v[q, 1])):
                    err = 1
                if not (math.isfinite(v[q, 2]) and math.isfinite(x[q, 0] + x[q, 1] + x[q, 2])):
                    err = 1
            if err != 0:
                break
        if err == 0:
            for q in range(n):
                if not (math.isfinite(v[q, 0] + v[q, 1] + v[q, 2] + w[q, 0] + w[q, 1] + w[q, 2])):
                    err = 1
        return nev, err, next_id

    return kernel


@numba.extending.register_jitable
def _gather_group(
    members, nf, act, n_active, pi, pj, x, v, w, ff, fm, cdrag, contact, hist,
    lidx, xl, vl, wl, v0l, w0l, ffl, fml, cdl, li, lj, cl, hl,
):  # fmt: skip
    # Copy the rolled-back particles members[:nf] (state at the step start, fluid force) and
    # the active pairs act[:n_active] (local particle indices, contact flag, history) into
    # compact arrays: the collision sub-steps then touch O(group) memory, not O(n).
    for a in range(nf):
        q = members[a]
        lidx[q] = a
        for c in range(3):
            xl[a, c] = x[q, c]
            vl[a, c] = v[q, c]
            wl[a, c] = w[q, c]
            v0l[a, c] = v[q, c]
            w0l[a, c] = w[q, c]
            ffl[a, c] = ff[q, c]
            fml[a, c] = fm[q, c]
        cdl[a] = cdrag[q]
    for ka in range(n_active):
        k = act[ka]
        li[ka] = lidx[pi[k]]
        lj[ka] = lidx[pj[k]]
        cl[ka] = contact[k]
        for h in range(hist.shape[1]):
            hl[ka, h] = hist[k, h]


@numba.extending.register_jitable
def _scatter_group(members, nf, act, n_active, x, v, w, contact, hist, box, xl, vl, wl, cl, hl):
    # Write the re-integrated group back (positions wrapped into the box).
    for a in range(nf):
        q = members[a]
        for c in range(3):
            x[q, c] = xl[a, c] % box
            v[q, c] = vl[a, c]
            w[q, c] = wl[a, c]
    for ka in range(n_active):
        k = act[ka]
        contact[k] = cl[ka]
        for h in range(hist.shape[1]):
            hist[k, h] = hl[ka, h]


@numba.extending.register_jitable
def _find(parent, a):
    # union-find root with path halving
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@numba.extending.register_jitable
def _bodies_from_bonds(pi, pj, contact, n, root, nxt, size):
    # rigid bodies = connected components of the bonded pairs: root[q] = smallest member,
    # nxt = member lists in ascending index order (−1 ends a list), size at the roots
    parent = np.arange(n)
    for k in range(pi.shape[0]):
        if contact[k] != 0:
            a = _find(parent, pi[k])
            b = _find(parent, pj[k])
            if a != b:
                parent[max(a, b)] = min(a, b)
    head = np.full(n, -1, np.int64)
    for q in range(n - 1, -1, -1):
        r = _find(parent, q)
        nxt[q] = head[r]
        head[r] = q
    for q in range(n):
        size[q] = 0
    for q in range(n):
        root[q] = head[_find(parent, q)]
        size[root[q]] += 1


@numba.extending.register_jitable
def _merge_bodies(ra, rb, root, nxt, size):
    # merge the ascending member lists of the bodies with roots ra != rb; returns the new root
    a, b = ra, rb
    if a < b:
        cur, a = a, nxt[a]
    else:
        cur, b = b, nxt[b]
    new = cur
    while a >= 0 and b >= 0:
        if a < b:
            nxt[cur], cur, a = a, a, nxt[a]
        else:
            nxt[cur], cur, b = b, b, nxt[b]
    nxt[cur] = a if a >= 0 else b
    size[new] = size[ra] + size[rb]
    q = new
    while q >= 0:
        root[q] = new
        q = nxt[q]
    return new


@numba.extending.register_jitable
def _gather(r, nxt, buf, start):
    # members of the body with root r into buf[start:]; returns the end
    q = r
    e = start
    while q >= 0:
        buf[e] = q
        e += 1
        q = nxt[q]
    return e


@functools.cache
def make_rigid_step_kernel(fluid_on: bool, saffman: bool, magnus: bool):
    """Compile the fluid-step kernel of the ``"hit-and-stick"`` kind (rigid agglomerates).

    Same arguments and results as the kernels of :func:`make_fluid_step_kernel` (the contact
    history beyond the event columns, ``n_sub``, ``flag_gap`` and ``min_steps`` are unused).
    Per particle step: the fluid force on every particle as in the other kinds; free flight of
    the singletons; a rigid-body step of every agglomerate (:func:`dnsdem.dem.rigid.body_step`;
    bodies in parallel chunks, each summed over its members in ascending index order); then
    the listed unbonded pairs whose spheres overlap (δ ≥ 0), in pair-list order, bond: a
    formation event at the end of the step with v_cn = (v_i − v_j)·n, and, for two different
    bodies, the move to touching (:func:`dnsdem.dem.rigid.touching_shift`) and the merge
    into one rigid body conserving momentum and angular momentum. An overlap inside one body
    (the second contact of two bodies merged in the same step) only bonds.
    """
    dep_key = dependency_key(*KERNEL_DEPENDENCIES)

    @numba.njit(nogil=True, fastmath=False, cache=True, parallel=True)
    def kernel(  # pragma: no cover - compiled
        x,
        v,
        w,
        field,
        h,
        kcode,
        ksup,
        pi,
        pj,
        contact,
        hist,
        pc,
        pf,
        mass,
        inertia,
        box,
        order,
        interp_every,
        dt_p,
        n_p,
        n_sub,
        t0,
        flag_gap,
        min_steps,
        next_id,
        ev_t,
        ev_i,
        ev_j,
        ev_k,
        ev_v,
        ev_id,
        force_avg,
        counters,
        n_threads,
    ):
        if dep_key < 0:  # never: ties the cached kernel to its dependencies' sources
            return 0, 9, next_id
        n = x.shape[0]
        m = pi.shape[0]
        uo = np.zeros((n, 6))
        ff = np.zeros((n, 3))
        fm = np.zeros((n, 3))
        xt = np.empty((n, 3))
        vt = np.empty((n, 3))
        wt = np.empty((n, 3))
        rel = np.zeros((n, 3))
        taylor = interp_every > 1
        grad = np.zeros((n, 9)) if taylor else np.zeros((1, 9))
        x_ref = np.zeros((n, 3)) if taylor else np.zeros((1, 3))
        u_ref = np.zeros((n, 3)) if taylor else np.zeros((1, 3))
        root = np.empty(n, np.int64)
        nxt = np.empty(n, np.int64)
        size = np.empty(n, np.int64)
        _bodies_from_bonds(pi, pj, contact, n, root, nxt, size)
        members = np.empty(n, np.int64)
        bstart = np.empty(n // 2 + 1, np.int64)
        bcount = np.empty(n // 2 + 1, np.int64)
        bprop = np.empty((n // 2 + 1, R.N_BODY))
        bbad = np.zeros(n // 2 + 1, np.bool_)
        buf = np.empty(n, np.int64)
        merged = np.empty(R.N_BODY)
        nev = 0
        err = 0
        dist = 2.0 * pc[C.PRM_RADIUS]
        inv_m = 1.0 / mass
        inv_i = 1.0 / inertia
        half = 0.5 * box
        cap = ev_t.shape[0]
        nchunk = max(1, min(n_threads, n // 512))
        for s in range(n_p):
            t = t0 + s * dt_p
            # --- fluid forces; free flight of every particle ------------------------------------
            fresh = fluid_on and s % interp_every == 0
            if fresh:
                for ch in numba.prange(nchunk):
                    interpolate_chunk(
                        field,
                        x,
                        order,
                        ch * n // nchunk,
                        (ch + 1) * n // nchunk,
                        h,
                        kcode,
                        ksup,
                        uo,
                        grad,
                        taylor,
                    )
            for ch in numba.prange(nchunk):
                for q in range(ch * n // nchunk, (ch + 1) * n // nchunk):
                    _particle_fluid_force(
                        q, fluid_on, saffman, magnus, taylor, fresh, pf, x, v, w, uo, grad,
                        x_ref, u_ref, box, ff, fm,
                    )  # fmt: skip
                    _free_flight(q, dt_p, inv_m, inv_i, n_p, ff, fm, x, v, w, xt, vt, wt, force_avg)
            # --- agglomerates move as rigid bodies (overwriting their members' free flight) ----
            nb = 0
            e = 0
            for q in range(n):
                if root[q] == q and size[q] > 1:
                    bstart[nb] = e
                    e = _gather(q, nxt, members, e)
                    bcount[nb] = e - bstart[nb]
                    nb += 1
            in_bodies = e
            nbc = max(1, min(n_threads, nb // 64))
            for ch in numba.prange(nbc):
                for bb in range(ch * nb // nbc, (ch + 1) * nb // nbc):
                    idx = members[bstart[bb] : bstart[bb] + bcount[bb]]
                    row = bprop[bb]
                    R.body_moments(idx, x, v, w, mass, inertia, box, rel, row)
                    bbad[bb] = not (row[R.B_EXTENT] < half)
                    if not bbad[bb]:
                        R.body_step(idx, ff, fm, mass, inertia, dt_p, rel, row, xt, vt, wt)
            for bb in range(nb):
                if bbad[bb] and math.isfinite(bprop[bb, R.B_EXTENT]):
                    err = 4
            if err != 0:
                break
            # --- overlaps bond, in pair-list order; two bodies merge ----------------------------
            for k in range(m):
                if contact[k] != 0:
                    continue
                i = pi[k]
                j = pj[k]
                dx = minimum_image(xt[j, 0] - xt[i, 0], box)
                dy = minimum_image(xt[j, 1] - xt[i, 1], box)
                dz = minimum_image(xt[j, 2] - xt[i, 2], box)
                r2 = dx * dx + dy * dy + dz * dz
                if not (r2 <= dist * dist):
                    continue
                if nev >= cap:
                    err = 3
                    break
                r = math.sqrt(r2)
                if r > 0.0:
                    nx, ny, nz = dx / r, dy / r, dz / r
                else:
                    nx, ny, nz = 1.0, 0.0, 0.0
                vcn = (
                    (vt[i, 0] - vt[j, 0]) * nx
                    + (vt[i, 1] - vt[j, 1]) * ny
                    + (vt[i, 2] - vt[j, 2]) * nz
                )
                contact[k] = 1
                for c in range(H_EVENT):
                    hist[k, c] = 0.0
                hist[k, H_T_START] = t + dt_p
                hist[k, H_VCN] = vcn
                hist[k, H_EVENT] = next_id
                ev_t[nev] = t + dt_p
                ev_i[nev] = i
                ev_j[nev] = j
                ev_k[nev] = 1
                ev_v[nev] = vcn
                ev_id[nev] = next_id
                next_id += 1
                nev += 1
                ra = root[i]
                rb = root[j]
                if ra == rb:
                    continue
                # move the two bodies to touching, split by mass (centre of mass kept)
                ea = _gather(ra, nxt, buf, 0)
                eb = _gather(rb, nxt, buf, ea)
                uax, uay, uaz = 0.0, 0.0, 0.0
                for a in range(ea):
                    uax += vt[buf[a], 0]
                    uay += vt[buf[a], 1]
                    uaz += vt[buf[a], 2]
                ubx, uby, ubz = 0.0, 0.0, 0.0
                for a in range(ea, eb):
                    ubx += vt[buf[a], 0]
                    uby += vt[buf[a], 1]
                    ubz += vt[buf[a], 2]
                na = ea
                nbm = eb - ea
                sx, sy, sz = R.touching_shift(
                    dx, dy, dz, ubx / nbm - uax / na, uby / nbm - uay / na,
                    ubz / nbm - uaz / na, dist, dt_p,
                )  # fmt: skip
                fa = nbm / eb
                fb = na / eb
                for a in range(ea):
                    q = buf[a]
                    xt[q, 0] -= fa * sx
                    xt[q, 1] -= fa * sy
                    xt[q, 2] -= fa * sz
                for a in range(ea, eb):
                    q = buf[a]
                    xt[q, 0] += fb * sx
                    xt[q, 1] += fb * sy
                    xt[q, 2] += fb * sz
                # one rigid motion with the members' total momentum and angular momentum
                rn = _merge_bodies(ra, rb, root, nxt, size)
                en = _gather(rn, nxt, buf, 0)
                idx = buf[:en]
                R.body_moments(idx, xt, vt, wt, mass, inertia, box, rel, merged)
                if not (merged[R.B_EXTENT] < half):
                    err = 4
                    break
                R.rigid_velocities(idx, rel, merged, vt, wt)
            if err != 0:
                break
            # --- commit ------------------------------------------------------------------------
            for ch in numba.prange(nchunk):
                for q in range(ch * n // nchunk, (ch + 1) * n // nchunk):
                    for c in range(3):
                        x[q, c] = xt[q, c] % box
                        v[q, c] = vt[q, c]
                        w[q, c] = wt[q, c]
            counters[0] += n
            counters[1] += n - in_bodies
            counters[4] += nb
        if err == 0:
            for q in range(n):
                if not (math.isfinite(v[q, 0] + v[q, 1] + v[q, 2] + w[q, 0] + w[q, 1] + w[q, 2])):
                    err = 1
                if not math.isfinite(x[q, 0] + x[q, 1] + x[q, 2]):
                    err = 1
        return nev, err, next_id

    return kernel


class DEMIntegrator:
    """The particle phase of dnsdem, advanced one fluid step at a time (module docstring).

    Parameters
    ----------
    contact : ContactModel; fluid : FluidForceModel, or None for no fluid forces
    box : L [L0]; dt_fluid : dt_F; dt_particle : dt_p; dt_collision : dt_C [T0]
        (dt_F/dt_p and dt_p/dt_C must be integers; dt_C is unused by ``"hit-and-stick"``,
        which also requires ``contact.lubrication.enabled`` false)
    kernel : interpolation kernel (``"roma3"``, ``"peskin4"``)
    v_max : bound on particle speeds for the search radius [U0]; skin : extra radius [L0]
    flag_gap : surface gap below which a pair is integrated with dt_C [L0]
        (default h_cut of the lubrication sub-model)
    min_contact_steps : minimum t_c(v_cn)/dt_C before :class:`IntegrationError`
    event_capacity : events per fluid step
    interpolate_every : interpolate u, ω and ∇u every this many particle steps (default 1,
        every step); in between, u(X) = u(X_ref) + ∇u(X_ref)·(X − X_ref) (the gradient of the
        same kernel interpolant) and ω is held. A particle moves ≤ v dt_F ≈ 0.03 Δx per fluid
        step, so the Taylor error is O(0.03²) of the variation of u over a cell.
    threads : threads of the per-particle loops (interpolation, fluid forces, free flight),
        capped by numba's pool (default: the whole pool); results do not depend on it.
    """

    def __init__(
        self,
        contact: C.ContactModel,
        fluid: FluidForceModel | None,
        *,
        box: float = 2.0 * math.pi,
        dt_fluid: float = 0.005,
        dt_particle: float = 2.5e-4,
        dt_collision: float = 6.25e-6,
        kernel: str = "roma3",
        v_max: float = 1.5,
        skin: float = 0.0,
        flag_gap: float | None = None,
        min_contact_steps: float = 20.0,
        event_capacity: int = 200_000,
        interpolate_every: int = 1,
        threads: int | None = None,
    ) -> None:
        if not isinstance(contact, C.ContactModel):
            raise ValueError("contact must be a ContactModel")
        if fluid is not None and not isinstance(fluid, FluidForceModel):
            raise ValueError("fluid must be a FluidForceModel or None")
        if contact.kind == "hit-and-stick" and contact.lubrication.enabled:
            raise ValueError(
                "lubrication is not resolved by the 'hit-and-stick' contact kind (rigid "
                "agglomerates; the approach of a pair is not integrated): use "
                "Lubrication(enabled=False)"
            )
        self.contact = contact
        self.fluid = fluid
        self.box = positive("box", box)
        self.dt_fluid = positive("dt_fluid", dt_fluid)
        self.dt_particle = positive("dt_particle", dt_particle)
        self.dt_collision = positive("dt_collision", dt_collision)
        self.n_particle = _ratio("dt_fluid/dt_particle", self.dt_fluid, self.dt_particle)
        self.n_sub = _ratio("dt_particle/dt_collision", self.dt_particle, self.dt_collision)
        self.kernel = choice("kernel", kernel, KERNELS)
        self.v_max = positive("v_max", v_max)
        self.skin = float(skin)
        if self.skin < 0:
            raise ValueError("skin must be >= 0")
        h_cut = contact.lubrication.cutoff_ratio * contact.radius
        self.flag_gap = h_cut if flag_gap is None else positive("flag_gap", flag_gap)
        self.min_contact_steps = positive("min_contact_steps", min_contact_steps)
        self.event_capacity = int(event_capacity)
        if int(interpolate_every) != interpolate_every or interpolate_every < 1:
            raise ValueError(f"interpolate_every must be an integer >= 1, got {interpolate_every}")
        if self.n_particle % int(interpolate_every):
            raise ValueError("interpolate_every must divide dt_fluid/dt_particle")
        self.interpolate_every = int(interpolate_every)
        pool = numba.config.NUMBA_NUM_THREADS
        if threads is not None and (int(threads) != threads or threads < 1):
            raise ValueError(f"threads must be an integer >= 1, got {threads}")
        self.threads = pool if threads is None else min(int(threads), pool)
        self.search_radius = (
            2.0 * contact.radius + self.flag_gap + 2.0 * self.v_max * self.dt_fluid + self.skin
        )
        self._pc = contact.pack()
        self._pf = fluid.pack() if fluid is not None else np.zeros(6)
        self._kernel = make_fluid_step_kernel(
            contact.kind_code,
            bool(contact.lubrication.enabled),
            fluid is not None,
            bool(fluid.saffman) if fluid is not None else False,
            bool(fluid.magnus) if fluid is not None else False,
        )
        self.next_event_id = 0
        self.counters = StepCounters()
        self._check_bond_resolution()
        self._ev = (
            np.empty(self.event_capacity),
            np.empty(self.event_capacity, np.int64),
            np.empty(self.event_capacity, np.int64),
            np.empty(self.event_capacity, np.int64),
            np.empty(self.event_capacity),
            np.empty(self.event_capacity),
        )
        self._cnt = np.zeros(5, np.int64)

    def _check_bond_resolution(self) -> None:
        c = self.contact
        if c.kind == "jkr":
            # small-oscillation period of a bond at zero load, k = dP/dδ = 1.8F_C/(6^{1/3}δ_C)
            k = 1.8 * c.pull_off_force / (6.0 ** (1.0 / 3.0) * c.critical_overlap)
            period = 2.0 * math.pi * math.sqrt(c.reduced_mass / k)
            if period < self.min_contact_steps * self.dt_collision:
                raise ValueError(
                    f"dt_collision = {self.dt_collision:g} resolves the bond oscillation "
                    f"(period {period:.3g}) with fewer than {self.min_contact_steps:g} steps; "
                    "lower dt_collision or use stiffness_scale < 1"
                )

    def pairs(self, particles: ParticleState, previous: PairTable | None = None) -> PairTable:
        """The neighbour pairs of the current positions, with histories carried over."""
        t0 = time.perf_counter()
        i, j = pair_list(particles.position, self.box, self.search_radius)
        self.counters.wall_neighbors += time.perf_counter() - t0
        if previous is None:
            return PairTable.empty(i, j, particles.n)
        return previous.rebuild(i, j)

    def fluid_step(
        self,
        particles: ParticleState,
        pairs: PairTable,
        field: np.ndarray | None,
        t0: float,
        force_avg: np.ndarray | None = None,
    ) -> EventBatch:
        """Advance ``particles`` (in place) from t0 by dt_F with the frozen ``field``.

        Parameters
        ----------
        particles : state (modified); pairs : table from :meth:`pairs` (modified)
        field : (6, N, N, N) fluid velocity and vorticity on the nodes, or None without fluid
        t0 : time at the start [T0]
        force_avg : optional (n, 3) array to which the fluid force on each particle averaged
            over the step is added (for two-way coupling)

        Returns
        -------
        EventBatch of the contact events. Raises :class:`IntegrationError` on failure.
        """
        n = particles.n
        if self.fluid is not None:
            if field is None or field.ndim != 4 or field.shape[0] != 6:
                raise ValueError("field must have shape (6, N, N, N)")
            fld = np.ascontiguousarray(field, dtype=np.float64)
            code, sup = KERNELS[self.kernel]
            h = self.box / fld.shape[1]
        else:
            fld = np.zeros((6, 1, 1, 1))
            code, sup, h = 0, 3, 1.0
        fa = np.zeros((n, 3)) if force_avg is None else force_avg
        # visit the particles in grid-cell order in the interpolation (memory locality)
        order = cell_order(particles.position, h, fld.shape[1])
        ev = self._ev
        cnt = self._cnt
        cnt[:] = 0
        t_start = time.perf_counter()
        nev, err, nxt = self._kernel(
            particles.position,
            particles.velocity,
            particles.angular_velocity,
            fld,
            h,
            code,
            sup,
            pairs.i,
            pairs.j,
            pairs.contact,
            pairs.hist,
            self._pc,
            self._pf,
            self.contact.mass,
            self.contact.moment_of_inertia,
            self.box,
            order,
            self.interpolate_every,
            self.dt_particle,
            self.n_particle,
            self.n_sub,
            float(t0),
            self.flag_gap,
            self.min_contact_steps,
            self.next_event_id,
            *ev,
            fa,
            cnt,
            self.threads,
        )
        self.counters.wall_kernel += time.perf_counter() - t_start
        self.next_event_id = int(nxt)
        c = self.counters
        c.particle_steps += int(cnt[0])
        c.free_particle_steps += int(cnt[1])
        c.collision_particle_substeps += int(cnt[2])
        c.collision_pair_substeps += int(cnt[3])
        c.agglomerate_steps += int(cnt[4])
        if err != _ERR_OK:
            raise IntegrationError(
                f"{_ERR_TEXT[int(err)]} in the fluid step starting at t = {t0:g}"
            )
        batch = EventBatch(
            ev[0][:nev].copy(),
            ev[1][:nev].copy(),
            ev[2][:nev].copy(),
            ev[3][:nev].copy(),
            ev[4][:nev].copy(),
            ev[5][:nev].astype(np.int64),
        )
        c.formations += int(np.sum(batch.kind == 1))
        c.breaks += int(np.sum(batch.kind == 2))
        return batch


def _ratio(name: str, a: float, b: float) -> int:
    r = a / b
    k = round(r)
    if k < 1 or abs(r - k) > 1e-9 * r:
        raise ValueError(f"{name} must be a positive integer, got {r:g}")
    return int(k)
