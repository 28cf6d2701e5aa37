"""The soft-contact fluid-step kernel (contact kinds ``"jkr"``, ``"elastic"``, ``"ghost"``).

Per particle step dt_p (seed Sec. II.A.3; ``docs/dem-models.md``, time stepping):

1. the step opening of :mod:`dnsdem.dem.particle_step`: fluid force and trial free flight of
   every particle;
2. the listed pairs that meet within the step — surface gap below ``flag_gap`` at the start or
   the end of the trial step, or an active contact — flag both particles;
3. unflagged particles commit their free flight; the flagged ones are rolled back to the step
   start and re-integrated with dt_C = dt_p/n_sub sub-steps with the pair law
   (:func:`dnsdem.dem.contact_laws.pair_interaction`) and the fluid force linearised about the
   step start: the drag −3πμd_p f(v − u) and the rotational drag follow the sub-step v, Ω, while
   u, ω, f and the lift forces keep their step-start values (τ_p ≥ 0.2 ≫ dt_p). The sub-steps
   interpolate nothing and evaluate no fluid force. They run on compact copies of the group's
   particles and pairs (the same arithmetic in the same order, on arrays that stay in cache).

Ghosts get no forces and no roll-back: overlaps are logged at the particle-step resolution.

With ``settled_agglomerates = "rigid"`` (and the exact isolated flight), agglomerates that
nothing can reach within the fluid step and whose members move as one rigid body cross it
first, in one exact rigid step each (:mod:`dnsdem.dem.settled`); they and their pairs then take
no part in the particle steps.

The rolled-back group falls into clusters, the connected components of its active pairs; no
pair links two clusters within the particle step, so each cluster runs all its collision
sub-steps on its own, and the clusters are shared among the threads in one parallel region per
particle step (no synchronisation per sub-step). The events of all clusters are then logged in
time and pair order, as one serial sweep would log them. From :data:`PARALLEL_PAIRS` active
pairs the pair forces of the second half of the pair list are summed apart and added after, as
in the earlier two-half sweep, which keeps results identical to those runs. Nothing depends on
the thread count.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from dnsdem.dem.components import find, link
from dnsdem.dem.contact import KIND_GHOST, PRM_EIJ, PRM_MIJ, PRM_R, PRM_RADIUS
from dnsdem.dem.contact_laws import pair_interaction
from dnsdem.dem.events import (
    ERR_COARSE,
    ERR_NAN,
    ERR_OK,
    ERR_OVERFLOW,
    EVENT_FORMED,
    EVENT_NONE,
    record_event,
)
from dnsdem.dem.fluid_forces import rotational_drag_coefficient
from dnsdem.dem.neighbors import minimum_image
from dnsdem.dem.particle_step import (
    FLIGHT_EXACT,
    all_finite,
    commit_flight,
    in_index_order,
    isolated_flights,
    step_opening,
    step_setup,
)
from dnsdem.dem.settled import is_soft_step, settled_flights
from dnsdem.dem.state import H_EVENT, H_VCN
from smolagg import jkr
from smolagg._jit import JIT, LOOP, cache_key

__all__ = ["PARALLEL_PAIRS", "make_soft_step_kernel"]

#: From this many pairs in contact or lubrication range, the pair forces of the two halves of
#: the pair list are summed apart (module docstring).
PARALLEL_PAIRS = 1024

_hertz_time = numba.njit(jkr.hertz_contact_time, **JIT)


@numba.extending.register_jitable(**LOOP)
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


@numba.extending.register_jitable(**LOOP)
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


@numba.extending.register_jitable(**LOOP)
def _cluster_layout(nf, n_active, li, lj, parent, lab, pstart, pidx, kstart, kidx):
    # Clusters = connected components of the active pairs over the group's local particles
    # 0 … nf − 1 (numbered by their smallest member): the particles of cluster c are
    # pidx[pstart[c]:pstart[c + 1]] (ascending), its pairs kidx[kstart[c]:kstart[c + 1]] (in
    # pair order). Within a particle step no pair links two clusters, so they are independent.
    for a in range(nf):
        parent[a] = a
    for ka in range(n_active):
        link(parent, li[ka], lj[ka])
    ncl = 0
    for a in range(nf):
        r = find(parent, a)
        if r == a:
            lab[a] = ncl
            ncl += 1
        else:
            lab[a] = lab[r]  # r < a: the root is the smallest member, labelled before
    for c in range(ncl + 1):
        pstart[c] = 0
        kstart[c] = 0
    for a in range(nf):
        pstart[lab[a] + 1] += 1
    for ka in range(n_active):
        kstart[lab[li[ka]] + 1] += 1
    for c in range(ncl):
        pstart[c + 1] += pstart[c]
        kstart[c + 1] += kstart[c]
    # fill (parent is reused as the fill cursor)
    for c in range(ncl):
        parent[c] = pstart[c]
    for a in range(nf):
        c = lab[a]
        pidx[parent[c]] = a
        parent[c] += 1
    for c in range(ncl):
        parent[c] = kstart[c]
    for ka in range(n_active):
        c = lab[li[ka]]
        kidx[parent[c]] = ka
        parent[c] += 1
    return ncl


@numba.extending.register_jitable(**LOOP)
def _cluster_chunks(ncl, pstart, kstart, n_threads, cbound):
    # split the clusters 0 … ncl − 1 into at most n_threads consecutive chunks of about equal
    # work (particles + pairs); returns the number of chunks, bounds in cbound
    nth = max(1, min(n_threads, ncl))
    total = pstart[ncl] + kstart[ncl]
    cbound[0] = 0
    c = 0
    for ch in range(1, nth):
        target = total * ch // nth
        while c < ncl and pstart[c] + kstart[c] < target:
            c += 1
        cbound[ch] = c
    cbound[nth] = ncl
    return nth


@numba.extending.register_jitable(**LOOP)
def _cluster_substeps(
    c0, c1, pstart, pidx, kstart, kidx, kind, lub, pc, li, lj, xl, vl, wl, v0l, w0l, ffl, fml,
    cdl, cfl, ctl, cf2, ct2, cl, hl, crot, inv_m, inv_i, box, t, dt_c, n_sub, n_active, halves,
    esub, eka, ekind, evcn,
):  # fmt: skip
    # All n_sub collision sub-steps of the clusters c0 … c1 − 1, one cluster after the other
    # (each particle sees the same arithmetic in the same order as in a sub-step over the whole
    # group). Pairs of the second half of the pair list (from PARALLEL_PAIRS on) add into
    # cf2, ct2, summed after, as the two halves of a serial sweep. Returns the events recorded
    # (sub-step, pair, kind, v_cn), or −1 when the buffers overflow.
    ne = 0
    cap = esub.shape[0]
    split = n_active // 2 if halves == 2 else n_active
    for c in range(c0, c1):
        for sub in range(n_sub):
            ts = t + sub * dt_c
            for b in range(pstart[c], pstart[c + 1]):
                a = pidx[b]
                # fluid force linearised about the step start
                for d in range(3):
                    cfl[a, d] = ffl[a, d] - cdl[a] * (vl[a, d] - v0l[a, d])
                    ctl[a, d] = fml[a, d] - crot * (wl[a, d] - w0l[a, d])
                    if halves == 2:
                        cf2[a, d] = 0.0
                        ct2[a, d] = 0.0
            for b in range(kstart[c], kstart[c + 1]):
                ka = kidx[b]
                i = li[ka]
                j = lj[ka]
                dx = minimum_image(xl[j, 0] - xl[i, 0], box)
                dy = minimum_image(xl[j, 1] - xl[i, 1], box)
                dz = minimum_image(xl[j, 2] - xl[i, 2], box)
                fo = cfl if ka < split else cf2
                to = ctl if ka < split else ct2
                e = pair_interaction(
                    kind, lub, pc, i, j, dx, dy, dz, vl, wl, cl, hl, ka, dt_c, ts, fo, to
                )
                if e != EVENT_NONE:
                    if ne >= cap:
                        return -1
                    esub[ne] = sub
                    eka[ne] = ka
                    ekind[ne] = e
                    evcn[ne] = hl[ka, H_VCN]
                    ne += 1
            for b in range(pstart[c], pstart[c + 1]):
                a = pidx[b]
                for d in range(3):
                    if halves == 2:
                        cfl[a, d] += cf2[a, d]
                        ctl[a, d] += ct2[a, d]
                    vl[a, d] += dt_c * cfl[a, d] * inv_m
                    wl[a, d] += dt_c * ctl[a, d] * inv_i
                    xl[a, d] += dt_c * vl[a, d]
    return ne


@numba.extending.register_jitable
def _log_group_events(
    nth,
    nloc,
    esub,
    eka,
    ekind,
    evcn,
    n_active,
    act,
    pi,
    pj,
    hl,
    t,
    dt_c,
    pc,
    min_steps,
    ev,
    nev,
    next_id,
    err,
):
    # Merge the clusters' events in (sub-step, pair) order into the event buffers: ids for
    # formations, the Hertz resolution check. Returns (nev, next_id, err).
    total = 0
    for ch in range(nth):
        if nloc[ch] < 0:
            return nev, next_id, ERR_OVERFLOW
        total += nloc[ch]
    if total == 0:
        return nev, next_id, err
    key = np.empty(total, np.int64)
    src = np.empty((total, 2), np.int64)
    e = 0
    for ch in range(nth):
        for r in range(nloc[ch]):
            key[e] = esub[ch, r] * n_active + eka[ch, r]
            src[e, 0] = ch
            src[e, 1] = r
            e += 1
    cap = ev[0].shape[0]
    for o in np.argsort(key, kind="mergesort"):
        ch, r = src[o, 0], src[o, 1]
        if nev >= cap:
            return nev, next_id, ERR_OVERFLOW
        ka = eka[ch, r]
        kind = ekind[ch, r]
        vcn = evcn[ch, r]
        ts = t + esub[ch, r] * dt_c
        if kind == EVENT_FORMED:
            hl[ka, H_EVENT] = next_id
            next_id += 1
            if vcn > 0.0:
                tc = _hertz_time(vcn, pc[PRM_MIJ], pc[PRM_R], pc[PRM_EIJ])
                if tc < min_steps * dt_c:
                    err = ERR_COARSE
        k = act[ka]
        nev = record_event(ev, nev, ts, pi[k], pj[k], kind, vcn, hl[ka, H_EVENT])
    return nev, next_id, err


@functools.cache
def make_soft_step_kernel(
    kind: int, lub: bool, fluid_on: bool, saffman: bool, magnus: bool,
    settle_speed: float = 0.0, soft_every: int = 1,
):  # fmt: skip
    """Compile the soft-contact fluid-step kernel for one combination of physics switches.

    ``kind`` is a :data:`dnsdem.dem.contact.KINDS` code other than ``"hit-and-stick"``; the
    switches are closure constants, so numba removes the disabled branches. The arguments and
    results are those described in :func:`dnsdem.dem.integrator.make_fluid_step_kernel`.
    With ``settle_speed`` > 0 [U0] and the exact isolated flight, the free and settled
    agglomerates cross the fluid step as rigid bodies (:mod:`dnsdem.dem.settled`) except on
    every ``soft_every``-th fluid step; their bonded pairs are then left out of the pair sweep.
    """
    ghost = kind == KIND_GHOST
    settle = settle_speed > 0.0 and not ghost
    key = cache_key()

    @numba.njit(parallel=True, **JIT)
    def kernel(  # pragma: no cover - compiled
        state, fluid, pairs, model, steps, next_id, ev, force_avg, counters, n_threads
    ):
        if key < 0:  # never: ties the cached kernel to the package sources
            return 0, ERR_NAN, next_id
        x, v, w = state
        pi, pj, contact, hist = pairs
        pc, pf, mass, inertia, box = model
        dt_p, n_p, n_sub, t0, flag_gap, min_steps = steps
        interp_every = fluid[5]
        taylor, buf, inv_m, inv_i, nchunk = step_setup(x, interp_every, mass, inertia, n_threads)
        _uo, ff, fm, xt, vt, wt, cdrag, _grad, _xr, _ur = buf
        n = x.shape[0]
        m = pi.shape[0]
        dt_c = dt_p / n_sub
        flag = np.zeros(n, np.bool_)
        active = np.zeros(m, np.bool_)
        members = np.empty(n, np.int64)
        dummy_f = np.zeros((n, 3))
        act = np.empty(m, np.int64)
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
        # clusters of the group (connected components of its active pairs) and their events
        parent = np.empty(n, np.int64)
        lab = np.empty(n, np.int64)
        pstart = np.empty(n + 1, np.int64)
        pidx = np.empty(n, np.int64)
        kstart = np.empty(n + 1, np.int64)
        kidx = np.empty(m, np.int64)
        cbound = np.empty(n_threads + 1, np.int64)
        nloc = np.zeros(n_threads, np.int64)
        ecap = ev[0].shape[0]
        esub = np.empty((n_threads, ecap), np.int64)
        eka = np.empty((n_threads, ecap), np.int64)
        ekind = np.empty((n_threads, ecap), np.int64)
        evcn = np.empty((n_threads, ecap))
        cdl = np.empty(n)
        li = np.empty(m, np.int64)
        lj = np.empty(m, np.int64)
        cl = np.empty(m, contact.dtype)
        hl = np.empty((m, hist.shape[1]))
        crot = rotational_drag_coefficient(pf)
        nev = 0
        err = ERR_OK
        rp = pc[PRM_RADIUS]
        cap = ev[0].shape[0]
        # --- particles without a listed pair: the whole fluid step at once -------------------
        fluid_rest, rest = isolated_flights(
            pi, pj, fluid, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box, dt_p, n_p,
            inv_m, inv_i, force_avg, counters, n_threads,
        )  # fmt: skip
        # --- free and settled agglomerates: the whole fluid step as rigid bodies --------------
        rigid = np.zeros(n if settle else 1, np.bool_)
        if settle and fluid[6] == FLIGHT_EXACT and not is_soft_step(t0, dt_p * n_p, soft_every):
            fluid_rest, rest, rigid = settled_flights(
                pi, pj, contact, hist, kind, pc, fluid_rest, rest, fluid_on, saffman, magnus,
                taylor, pf, x, v, w, buf, box, dt_p * n_p, force_avg, mass, inertia, rp,
                settle_speed, counters, n_p, n_threads,
            )  # fmt: skip
        n_rest = rest.shape[0]
        rch = max(1, min(nchunk, n_rest // 512))
        fluid_seq = in_index_order(fluid_rest, rest)
        for s in range(n_p):
            t = t0 + s * dt_p
            # --- free flight of the particles with listed pairs ---------------------------------
            fresh = fluid_on and s % interp_every == 0
            fl = fluid_rest if fresh else fluid_seq
            for ch in numba.prange(rch):
                step_opening(
                    ch * n_rest // rch, (ch + 1) * n_rest // rch, fl, fluid_on, saffman, magnus,
                    taylor, fresh, pf, x, v, w, buf, box, dt_p, n_p, inv_m, inv_i, force_avg,
                )  # fmt: skip
            flag[:] = False
            # --- who meets whom within the step -------------------------------------------------
            n_active = 0
            for k in range(m):
                i = pi[k]
                j = pj[k]
                if settle and rigid[i]:  # a pair inside a body that crossed the step rigidly
                    continue
                if ghost:
                    dx = minimum_image(xt[j, 0] - xt[i, 0], box)
                    dy = minimum_image(xt[j, 1] - xt[i, 1], box)
                    dz = minimum_image(xt[j, 2] - xt[i, 2], box)
                    was = contact[k]
                    e = pair_interaction(
                        kind, False, pc, i, j, dx, dy, dz, vt, wt, contact, hist, k, dt_p,
                        t + dt_p, dummy_f, dummy_f,
                    )  # fmt: skip
                    if e != EVENT_NONE:
                        if nev >= cap:
                            err = ERR_OVERFLOW
                            break
                        if e == EVENT_FORMED:
                            hist[k, H_EVENT] = next_id
                            next_id += 1
                        nev = record_event(
                            ev, nev, t + dt_p, i, j, e, hist[k, H_VCN], hist[k, H_EVENT]
                        )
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
            if err != ERR_OK:
                break
            # --- commit the free flights ---------------------------------------------------------
            nf = 0
            for r in range(n_rest):
                q = rest[r]
                if flag[q]:
                    members[nf] = q
                    nf += 1
                else:
                    commit_flight(q, xt, vt, wt, x, v, w, box)
            counters[0] += n_rest
            counters[1] += n_rest - nf
            # --- roll back the interacting groups and re-integrate with dt_C --------------------
            if nf > 0 and not ghost:
                _gather_group(
                    members, nf, act, n_active, pi, pj, x, v, w, ff, fm, cdrag, contact, hist,
                    lidx, xl, vl, wl, v0l, w0l, ffl, fml, cdl, li, lj, cl, hl,
                )  # fmt: skip
                halves = 2 if n_active >= PARALLEL_PAIRS else 1
                ncl = _cluster_layout(nf, n_active, li, lj, parent, lab, pstart, pidx, kstart, kidx)
                nth = _cluster_chunks(ncl, pstart, kstart, n_threads, cbound)
                for ch in numba.prange(nth):
                    nloc[ch] = _cluster_substeps(
                        cbound[ch], cbound[ch + 1], pstart, pidx, kstart, kidx, kind, lub, pc,
                        li, lj, xl, vl, wl, v0l, w0l, ffl, fml, cdl, cfl, ctl, cf2, ct2, cl, hl,
                        crot, inv_m, inv_i, box, t, dt_c, n_sub, n_active, halves, esub[ch],
                        eka[ch], ekind[ch], evcn[ch],
                    )  # fmt: skip
                # the events in time and pair order, as a serial loop would log them
                nev, next_id, err = _log_group_events(
                    nth, nloc, esub, eka, ekind, evcn, n_active, act, pi, pj, hl, t, dt_c, pc,
                    min_steps, ev, nev, next_id, err,
                )  # fmt: skip
                counters[2] += nf * n_sub
                counters[3] += n_active * n_sub
                _scatter_group(members, nf, act, n_active, x, v, w, contact, hist, box,
                               xl, vl, wl, cl, hl)  # fmt: skip
            # --- sanity ---------------------------------------------------------------------
            for a in range(nf):
                q = members[a]
                if not (math.isfinite(v[q, 0]) and math.isfinite(v[q, 1])):
                    err = ERR_NAN
                if not (math.isfinite(v[q, 2]) and math.isfinite(x[q, 0] + x[q, 1] + x[q, 2])):
                    err = ERR_NAN
            if err != ERR_OK:
                break
        if err == ERR_OK:
            err = all_finite(x, v, w)
        return nev, err, next_id

    return kernel
