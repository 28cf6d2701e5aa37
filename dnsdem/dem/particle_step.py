"""The opening of every particle step, shared by the soft-contact and the rigid-body kernels.

At the start of each particle step dt_p the fluid velocity and vorticity at the particles are
interpolated from the frozen field (every ``interp_every`` steps; in between u is extrapolated
to first order with the gradient of the same interpolant, u(X) = u(X_ref) + ∇u·(X − X_ref), and
ω is held), the fluid force and torque are evaluated (:func:`dnsdem.dem.fluid_forces.
fluid_force_torque`), and every particle takes a trial free flight by symplectic Euler
(v, Ω from the forces at the start, then X). A particle with no neighbour in reach may instead
cross the whole fluid step in one step exact for linear drag (:func:`exact_flights`). The
functions here work on one chunk of particles;
the kernels call them inside their ``prange`` loops, one chunk per thread, and every particle's
update is independent of the others, so results do not depend on the thread count.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from dnsdem.dem.events import ERR_NAN, ERR_OK
from dnsdem.dem.fluid_forces import (
    fluid_force_torque_at,
    linear_drag_coefficient,
    rotational_drag_coefficient,
)
from dnsdem.dem.neighbors import minimum_image
from dnsdem.interpolation import interpolate_chunk
from smolagg._jit import JIT, LOOP

__all__ = [
    "FLIGHT_EXACT",
    "FLIGHT_SUBSTEPS",
    "FlightBuffers",
    "all_finite",
    "commit_flight",
    "exact_flights",
    "flight_buffers",
    "in_index_order",
    "isolated_flight",
    "isolated_flights",
    "linearised_fluid_forces",
    "split_isolated",
    "step_opening",
    "step_setup",
]


#: Codes of :data:`dnsdem.config.ISOLATED_FLIGHTS`, the 7th entry of the ``fluid`` tuple.
FLIGHT_SUBSTEPS = 0
FLIGHT_EXACT = 1


@numba.extending.register_jitable
def flight_buffers(n, taylor):
    """Work arrays of the step opening for n particles: (uo (n, 6) fluid velocity and vorticity,
    ff, fm (n, 3) fluid force and torque, xt, vt, wt (n, 3) trial state, cdrag (n,) linear drag
    coefficient, grad (n, 9) ∇u, x_ref, u_ref (n, 3) where u was last interpolated); the last
    three are (1, ·) placeholders without Taylor extrapolation."""
    m = n if taylor else 1
    return (
        np.zeros((n, 6)),
        np.zeros((n, 3)),
        np.zeros((n, 3)),
        np.empty((n, 3)),
        np.empty((n, 3)),
        np.empty((n, 3)),
        np.zeros(n),
        np.zeros((m, 9)),
        np.zeros((m, 3)),
        np.zeros((m, 3)),
    )


@numba.extending.register_jitable
def step_setup(x, interp_every, mass, inertia, n_threads):
    """What both kernels derive first: (Taylor extrapolation on, :func:`flight_buffers`, 1/m,
    1/I, number of particle chunks — one per thread, at least 512 particles each)."""
    n = x.shape[0]
    taylor = interp_every > 1
    chunks = max(1, min(n_threads, n // 512))
    return taylor, flight_buffers(n, taylor), 1.0 / mass, 1.0 / inertia, chunks


#: Names of the entries of :func:`flight_buffers`, in order.
FlightBuffers = ("uo", "ff", "fm", "xt", "vt", "wt", "cdrag", "grad", "x_ref", "u_ref")


@numba.extending.register_jitable(**LOOP)
def _fluid_at(q, fluid_on, taylor, fresh, x, uo, grad, x_ref, u_ref, box):
    # u at particle q for this step, in uo[q]: fresh from the interpolation (then X, u become
    # the reference of the Taylor expansion) or extrapolated to first order about X_ref
    if taylor and fresh:
        for c in range(3):
            x_ref[q, c] = x[q, c]
            u_ref[q, c] = uo[q, c]
    elif taylor and fluid_on:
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


@numba.extending.register_jitable(**LOOP)
def _store_force(q, fluid_on, saffman, magnus, pf, v, w, uo, ff, fm, cdrag):
    # particle q's fluid force and torque into ff[q], fm[q] (0 without fluid) and, with fluid,
    # its linear drag coefficient into cdrag[q]; stored as 0 + F, the sum into a cleared force
    # that the earlier code formed (it differs from F only in the sign of a zero)
    fx = fy = fz = tx = ty = tz = 0.0
    if fluid_on:
        fx, fy, fz, tx, ty, tz, fcrowd = fluid_force_torque_at(pf, saffman, magnus, v, w, uo, q)
        cdrag[q] = linear_drag_coefficient(pf, fcrowd)
    ff[q, 0] = 0.0 + fx
    ff[q, 1] = 0.0 + fy
    ff[q, 2] = 0.0 + fz
    fm[q, 0] = 0.0 + tx
    fm[q, 1] = 0.0 + ty
    fm[q, 2] = 0.0 + tz


@numba.extending.register_jitable(**LOOP)
def _opening_run(
    lo, hi, order, n_steps, commit, fluid_on, saffman, magnus, taylor, fresh, pf, x, v, w, buf,
    box, dt_p, n_p, inv_m, inv_i, force_avg,
):  # fmt: skip
    # n_steps particle steps, back to back, of each particle order[lo:hi]: the step opening
    # (u with the interpolation fresh at the first step if ``fresh``; fluid force and torque;
    # linear drag coefficient; trial free flight) and, with ``commit``, the commit.
    uo, ff, fm, xt, vt, wt, cdrag, grad, x_ref, u_ref = buf
    for k in range(lo, hi):
        q = order[k]
        for s in range(n_steps):
            _fluid_at(q, fluid_on, taylor, fresh and s == 0, x, uo, grad, x_ref, u_ref, box)
            _store_force(q, fluid_on, saffman, magnus, pf, v, w, uo, ff, fm, cdrag)
            for c in range(3):
                force_avg[q, c] += ff[q, c] / n_p
                vt[q, c] = v[q, c] + dt_p * ff[q, c] * inv_m
                wt[q, c] = w[q, c] + dt_p * fm[q, c] * inv_i
                xt[q, c] = x[q, c] + dt_p * vt[q, c]
            if commit:
                commit_flight(q, xt, vt, wt, x, v, w, box)


@numba.extending.register_jitable
def step_opening(
    lo, hi, fluid, fluid_on, saffman, magnus, taylor, fresh, pf, x, v, w, buf, box, dt_p, n_p,
    inv_m, inv_i, force_avg,
):  # fmt: skip
    """The opening of a particle step for the particles ``order[lo:hi]`` (one thread's chunk).

    ``fluid`` = (field, h, kernel code, kernel support, cell order, interp_every, isolated
    flight code) and ``buf``
    (:func:`flight_buffers`); ``taylor``: u is extrapolated between interpolations; ``fresh``:
    interpolate u, ω (and ∇u with ``taylor``) at this step; n_p particle steps make the fluid
    step. Then each particle's fluid force
    and torque, its linear drag coefficient (for the linearised force of the collision
    sub-steps) and its trial free flight; the fluid force enters ``force_avg`` divided by the
    particle steps of the fluid step. Particles are visited in the order of ``fluid`` (grid-cell
    order where the step interpolates, :func:`in_index_order` between); each update is
    independent of the others, so the order changes nothing in the result.
    """
    field, h, kcode, ksup, order, _every, _flight = fluid
    uo, _ff, _fm, _xt, _vt, _wt, _cd, grad, _xr, _ur = buf
    if fresh:
        interpolate_chunk(field, x, order, lo, hi, h, kcode, ksup, uo, grad, taylor)
    _opening_run(
        lo, hi, order, 1, False, fluid_on, saffman, magnus, taylor, fresh, pf, x, v, w, buf, box,
        dt_p, n_p, inv_m, inv_i, force_avg,
    )  # fmt: skip


@numba.extending.register_jitable
def in_index_order(fluid, particles):
    """``fluid`` with its visiting order replaced by ``particles`` (the same set in ascending
    index order). The kernels pass it to :func:`step_opening` on the steps that interpolate
    nothing: the per-particle arrays are then read and written in memory order, which is
    1.3–1.6× faster than the cell order for the same, independent updates (the cell order
    keeps the field reads of the interpolating steps close)."""
    field, h, kcode, ksup, _order, every, flight = fluid
    return (field, h, kcode, ksup, particles, every, flight)


@numba.extending.register_jitable
def isolated_flight(
    lo, hi, fluid, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box, dt_p, n_p, inv_m,
    inv_i, force_avg,
):  # fmt: skip
    """All n_p particle steps of the fluid step for the particles ``fluid[4][lo:hi]``, which
    have no pair in the neighbour list and so can meet nobody within the fluid step.

    Each particle runs its steps back to back (its state stays in registers and cache), with
    u, ω (and ∇u) interpolated for the whole chunk at the same steps as the step-by-step loop
    (every ``interp_every``) and at the same positions. Step by step, each particle sees the
    arithmetic of :func:`step_opening` followed by :func:`commit_flight`, in the same order, so
    the result is bit for bit that of the step-by-step loop. With the flight code
    ``FLIGHT_EXACT`` each particle takes the fluid step in one :func:`exact_flights` instead."""
    field, h, kcode, ksup, order, every, flight = fluid
    uo, _ff, _fm, _xt, _vt, _wt, _cd, grad, _xr, _ur = buf
    if flight == FLIGHT_EXACT:
        if fluid_on:
            interpolate_chunk(field, x, order, lo, hi, h, kcode, ksup, uo, grad, taylor)
        exact_flights(
            lo, hi, order, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box, dt_p * n_p,
            inv_m, inv_i, force_avg,
        )  # fmt: skip
        return
    for s0 in range(0, n_p, every):
        if fluid_on:
            interpolate_chunk(field, x, order, lo, hi, h, kcode, ksup, uo, grad, taylor)
        _opening_run(
            lo, hi, order, min(every, n_p - s0), True, fluid_on, saffman, magnus, taylor,
            fluid_on, pf, x, v, w, buf, box, dt_p, n_p, inv_m, inv_i, force_avg,
        )  # fmt: skip


@numba.extending.register_jitable(**LOOP)
def exact_flights(
    lo, hi, order, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box, dt, inv_m, inv_i,
    force_avg,
):  # fmt: skip
    """The particles order[lo:hi] across a whole fluid step dt [T0], each in one step exact for
    linear drag (u, ω and, with ``taylor``, ∇u interpolated into ``buf`` at the start).

    With the force split into the linear drag b m (u − v) (b = 3πμd_p f/m at the start's
    crowding factor f, seed Eq. 4a) and the rest L (lift: Saffman, Magnus, held at the start's
    value), dv/dt = b(u − v) + L/m is solved exactly: with the terminal velocity U = u + L/(b m)
    and e = exp(−b dt),

        v(dt) = U + (v0 − U) e,    X(dt) = X0 + U dt + (v0 − U)(1 − e)/b.

    u is taken at the step's midpoint, u0 + ∇u·ΔX/2 with ΔX the displacement under u0 (second
    order in the Taylor extrapolation; without it u0). The rotation relaxes to half the
    vorticity in the same way (seed Eq. 4b): Ω(dt) = ω/2 + (Ω0 − ω/2) exp(−b_r dt). The fluid
    force averaged over the step, m (v(dt) − v0)/dt, enters ``force_avg`` (the particle's
    whole momentum change is the fluid's)."""
    uo, _ff, _fm, _xt, _vt, _wt, _cd, grad, x_ref, u_ref = buf
    br = rotational_drag_coefficient(pf) * inv_i
    er = math.exp(-br * dt)
    for k in range(lo, hi):
        q = order[k]
        if not fluid_on:
            for c in range(3):
                x[q, c] = (x[q, c] + dt * v[q, c]) % box
            continue
        _fluid_at(q, fluid_on, taylor, True, x, uo, grad, x_ref, u_ref, box)
        fx, fy, fz, _tx, _ty, _tz, fcrowd = fluid_force_torque_at(pf, saffman, magnus, v, w, uo, q)
        b = linear_drag_coefficient(pf, fcrowd) * inv_m
        e = math.exp(-b * dt)
        g = -math.expm1(-b * dt) / b  # (1 − e)/b
        # the lift per mass: the whole force less the drag b m (u0 − v0)
        lx = (0.0 + fx) * inv_m - b * (uo[q, 0] - v[q, 0])  # 0 + F as in _store_force
        ly = (0.0 + fy) * inv_m - b * (uo[q, 1] - v[q, 1])
        lz = (0.0 + fz) * inv_m - b * (uo[q, 2] - v[q, 2])
        ux, uy, uz = uo[q, 0], uo[q, 1], uo[q, 2]
        if taylor:
            hx = 0.5 * ((ux + lx / b) * dt + (v[q, 0] - ux - lx / b) * g)
            hy = 0.5 * ((uy + ly / b) * dt + (v[q, 1] - uy - ly / b) * g)
            hz = 0.5 * ((uz + lz / b) * dt + (v[q, 2] - uz - lz / b) * g)
            ux, uy, uz = (
                uo[q, 0] + grad[q, 0] * hx + grad[q, 1] * hy + grad[q, 2] * hz,
                uo[q, 1] + grad[q, 3] * hx + grad[q, 4] * hy + grad[q, 5] * hz,
                uo[q, 2] + grad[q, 6] * hx + grad[q, 7] * hy + grad[q, 8] * hz,
            )
        term = (ux + lx / b, uy + ly / b, uz + lz / b)
        for c in range(3):
            v0 = v[q, c]
            v1 = term[c] + (v0 - term[c]) * e
            x[q, c] = (x[q, c] + term[c] * dt + (v0 - term[c]) * g) % box
            v[q, c] = v1
            force_avg[q, c] += (v1 - v0) / (dt * inv_m)
            half = 0.5 * uo[q, 3 + c]
            w[q, c] = half + (w[q, c] - half) * er


@numba.extending.register_jitable(**LOOP)
def linearised_fluid_forces(
    lo, hi, order, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box
):  # fmt: skip
    """The fluid force of the particles order[lo:hi] at the start of a fluid step (u, ω
    interpolated into ``buf``) split as in :func:`exact_flights`: the linear drag coefficient
    c = 3πμd_p f [M0/T0] at the start's crowding factor into ``cdrag[q]`` and the rest,
    F − c(u − v) (lift), into ``ff[q]`` (both 0 without fluid). The torque is linear in Ω
    already (``fm[q]``)."""
    uo, ff, fm, _xt, _vt, _wt, cdrag, grad, x_ref, u_ref = buf
    for k in range(lo, hi):
        q = order[k]
        _fluid_at(q, fluid_on, taylor, True, x, uo, grad, x_ref, u_ref, box)
        cdrag[q] = 0.0
        _store_force(q, fluid_on, saffman, magnus, pf, v, w, uo, ff, fm, cdrag)
        for c in range(3):
            ff[q, c] -= cdrag[q] * (uo[q, c] - v[q, c])


@numba.extending.register_jitable(**LOOP)
def commit_flight(q, xt, vt, wt, x, v, w, box):
    """Accept particle q's trial step: x (wrapped into the box), v, Ω from the trial state
    xt, vt, wt of :func:`flight_buffers`."""
    for c in range(3):
        x[q, c] = xt[q, c] % box
        v[q, c] = vt[q, c]
        w[q, c] = wt[q, c]


@numba.extending.register_jitable(**LOOP)
def all_finite(x, v, w):
    """``ERR_OK`` if every position, velocity and angular velocity is finite, else ``ERR_NAN``."""
    for q in range(x.shape[0]):
        s = v[q, 0] + v[q, 1] + v[q, 2] + w[q, 0] + w[q, 1] + w[q, 2]
        if not (math.isfinite(s) and math.isfinite(x[q, 0] + x[q, 1] + x[q, 2])):
            return ERR_NAN
    return ERR_OK


@numba.extending.register_jitable
def split_isolated(pi, pj, fluid, n, n_p, n_threads, counters):
    """The particles with no pair in the neighbour list (``pi``, ``pj``) and the others: returns
    (``fluid`` with the isolated ones in cell order, ``fluid`` with the others in cell order,
    the others ascending, the number of chunks for the isolated flights), and counts the
    isolated particles' steps as particle, free and isolated steps."""
    field, h, kcode, ksup, order, every, flight = fluid
    paired = np.zeros(n, np.bool_)
    for k in range(pi.shape[0]):
        paired[pi[k]] = True
        paired[pj[k]] = True
    in_list = paired[order]
    order_iso = order[~in_list]
    n_iso = order_iso.shape[0]
    counters[0] += n_iso * n_p
    counters[1] += n_iso * n_p
    counters[5] += n_iso * n_p
    return (
        (field, h, kcode, ksup, order_iso, every, flight),
        (field, h, kcode, ksup, order[in_list], every, flight),
        np.nonzero(paired)[0],
        max(1, min(n_threads, n_iso // 512)),
    )


@numba.njit(parallel=True, **JIT)
def isolated_flights(
    pi, pj, fluid, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box, dt_p, n_p, inv_m,
    inv_i, force_avg, counters, n_threads,
):  # fmt: skip  # pragma: no cover - compiled
    """The isolated particles' whole fluid step (:func:`split_isolated`, then
    :func:`isolated_flight` in one chunk per thread); returns (``fluid`` of the others, the
    others ascending)."""
    fluid_iso, fluid_rest, rest, ich = split_isolated(pi, pj, fluid, x.shape[0], n_p, n_threads,
                                                      counters)  # fmt: skip
    n_iso = fluid_iso[4].shape[0]
    for ch in numba.prange(ich):
        isolated_flight(
            ch * n_iso // ich, (ch + 1) * n_iso // ich, fluid_iso, fluid_on, saffman, magnus,
            taylor, pf, x, v, w, buf, box, dt_p, n_p, inv_m, inv_i, force_avg,
        )  # fmt: skip
    return fluid_rest, rest
