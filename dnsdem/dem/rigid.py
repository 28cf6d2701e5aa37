"""Rigid agglomerates of the ``"hit-and-stick"`` contact kind: the rigid-body laws.

Particles bonded by hit-and-stick contacts move as one rigid body; the contact mechanics is not
resolved (no dt_C, no contact forces). A body of A identical spheres (mass m, moment of inertia
I_p = 2/5 m r_p²) with members at x_q has

* mass M = A m and centre of mass X = (1/A) Σ x_q (periodic: offsets from the body's first
  member by minimum image, valid while the body's extent is below L/2);
* offsets r_q = x_q − X, and the world inertia tensor about X
  I = Σ m(|r_q|² 1 − r_q r_qᵀ) + A I_p 1;
* velocity V = (1/A) Σ v_q and angular momentum about X L = Σ [m r_q × (v_q − V) + I_p w_q]:
  the total linear and angular momentum of the members, whatever their velocities. For a rigid
  state (v_q = V + Ω × r_q, w_q = Ω) L = IΩ, so no extra state is stored: V, Ω = I⁻¹L and L follow
  from the members' v and w.

One particle step dt of a body under the fluid forces f_q and torques τ_q on its members
(:func:`body_step`): F = Σ f_q, T = Σ (r_q × f_q + τ_q); V′ = V + dt F/M; L′ = L + dt T;
Ω* = I⁻¹L′; r_q′ = R(Ω* dt) r_q (Rodrigues, :func:`rotate`: an exact rotation, so distances
are kept to round-off); X′ = X + dt V′; then Ω′ = I′⁻¹L′ with the inertia tensor of the rotated
body, v_q′ = V′ + Ω′ × r_q′ and w_q′ = Ω′. Without torque L is conserved to round-off. A single
sphere reduces to the free flight v′ = v + dt f/m, w′ = w + dt τ/I_p, x′ = x + dt v′.

Two bodies that touch merge (:func:`touching_shift`, :func:`body_moments`,
:func:`rigid_velocities`): they are first moved apart to touching, split by mass so that the
common centre of mass stays put, then the members' momenta are projected onto one rigid
motion: V and L of the union (the identities above) are kept, Ω = I⁻¹L. Linear momentum and the
angular momentum about the new centre of mass are therefore conserved to round-off.

With ``isolated_flight = "exact"`` a free body (one that can meet nothing within the fluid
step, :func:`free_bodies`) crosses the fluid step in one step instead
(:func:`body_exact_flight`): with its geometry and the fluid frozen over the step, the drag on
its members is linear in (V, Ω), and the 6×6 linear system is solved exactly
(:func:`drag_propagators`).

All laws are plain ``math`` code (``register_jitable``): the rigid fluid-step kernel of this
module (:func:`make_rigid_step_kernel`) compiles them, the tests call them directly. The bodies
are the connected components of the bonds (:mod:`dnsdem.dem.components`), rebuilt at every
fluid step, with their member lists kept in ascending index order, so a run does not depend on
where it was checkpointed.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from dnsdem.dem.components import find, union_bonds
from dnsdem.dem.contact import PRM_RADIUS
from dnsdem.dem.contact_laws import open_contact
from dnsdem.dem.events import (
    ERR_EXTENT,
    ERR_OK,
    ERR_OVERFLOW,
    EVENT_FORMED,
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
    linearised_fluid_forces,
    step_opening,
    step_setup,
)
from dnsdem.dem.state import H_EVENT
from dnsdem.interpolation import interpolate_chunk
from smolagg._jit import JIT, LOOP, cache_key

__all__ = [
    "B_EXTENT",
    "B_INERTIA",
    "B_L",
    "B_MASS",
    "B_V",
    "B_X",
    "N_BODY",
    "blocked_bodies",
    "bodies_from_bonds",
    "body_exact_flight",
    "body_moments",
    "body_step",
    "drag_propagators",
    "free_body_exact_flights",
    "make_rigid_step_kernel",
    "merge_bodies",
    "rigid_velocities",
    "rotate",
    "solve_inertia",
    "split_free_bodies",
    "touching_shift",
]

#: Layout of a body vector: mass M (0), centre of mass X (1:4), velocity V (4:7), angular
#: momentum L about X (7:10), inertia tensor about X (10:16: xx, yy, zz, xy, xz, yz), largest
#: extent of the member centres along a box axis (16).
B_MASS, B_X, B_V, B_L, B_INERTIA, B_EXTENT = 0, 1, 4, 7, 10, 16
N_BODY = 17


@numba.extending.register_jitable(**LOOP)
def rotate(rx, ry, rz, tx, ty, tz):
    """Vector r rotated by the rotation vector θ (axis θ/|θ|, angle |θ| [rad]), Rodrigues:
    r′ = r cos θ + (k × r) sin θ + k (k·r)(1 − cos θ), with 1 − cos θ = 2 sin²(θ/2).

    Returns the components (x, y, z) of r′ [units of r]."""
    th = math.sqrt(tx * tx + ty * ty + tz * tz)
    if th == 0.0:
        return rx, ry, rz
    kx, ky, kz = tx / th, ty / th, tz / th
    c = math.cos(th)
    s = math.sin(th)
    h = math.sin(0.5 * th)
    omc = 2.0 * h * h
    kr = (kx * rx + ky * ry + kz * rz) * omc
    cx = ky * rz - kz * ry
    cy = kz * rx - kx * rz
    cz = kx * ry - ky * rx
    return rx * c + cx * s + kx * kr, ry * c + cy * s + ky * kr, rz * c + cz * s + kz * kr


@numba.extending.register_jitable(**LOOP)
def solve_inertia(a, lx, ly, lz):
    """Ω = I⁻¹L for the symmetric tensor I in ``a[0:6]`` = (xx, yy, zz, xy, xz, yz)
    [M0 L0²] and L [M0 L0² /T0]: Cramer's rule (I is positive definite: A I_p 1 is added).

    Returns (Ωx, Ωy, Ωz) [1/T0]."""
    xx, yy, zz, xy, xz, yz = a[0], a[1], a[2], a[3], a[4], a[5]
    c00 = yy * zz - yz * yz
    c01 = xz * yz - xy * zz
    c02 = xy * yz - xz * yy
    c11 = xx * zz - xz * xz
    c12 = xy * xz - xx * yz
    c22 = xx * yy - xy * xy
    det = xx * c00 + xy * c01 + xz * c02
    return (
        (c00 * lx + c01 * ly + c02 * lz) / det,
        (c01 * lx + c11 * ly + c12 * lz) / det,
        (c02 * lx + c12 * ly + c22 * lz) / det,
    )


@numba.extending.register_jitable(**LOOP)
def _inertia(idx, rel, mass, ip, b):
    # I = Σ m(|r|²1 − r rᵀ) + A I_p 1 into b[B_INERTIA:]
    for c in range(6):
        b[B_INERTIA + c] = 0.0
    for a in range(idx.shape[0]):
        q = idx[a]
        rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
        b[B_INERTIA] += mass * (ry * ry + rz * rz)
        b[B_INERTIA + 1] += mass * (rx * rx + rz * rz)
        b[B_INERTIA + 2] += mass * (rx * rx + ry * ry)
        b[B_INERTIA + 3] -= mass * rx * ry
        b[B_INERTIA + 4] -= mass * rx * rz
        b[B_INERTIA + 5] -= mass * ry * rz
    a_ip = idx.shape[0] * ip
    b[B_INERTIA] += a_ip
    b[B_INERTIA + 1] += a_ip
    b[B_INERTIA + 2] += a_ip


@numba.extending.register_jitable(**LOOP)
def body_moments(idx, x, v, w, mass, ip, box, rel, b):
    """Mass, centre of mass, velocity, angular momentum, inertia tensor and extent of the body
    whose members are ``idx`` (module docstring).

    Parameters
    ----------
    idx : int64 member indices (the first is the reference of the periodic unwrapping);
    x, v, w : (n, 3) positions [L0], velocities [U0], angular velocities [1/T0];
    mass : m; ip : I_p [M0 L0²]; box : L [L0];
    rel : (n, 3) output: the offsets r_q = x_q − X of the members [L0];
    b : (N_BODY,) output body vector (``B_*``).
    """
    q0 = idx[0]
    na = idx.shape[0]
    sx, sy, sz = 0.0, 0.0, 0.0
    lox, loy, loz, hix, hiy, hiz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for a in range(na):
        q = idx[a]
        dx = minimum_image(x[q, 0] - x[q0, 0], box)
        dy = minimum_image(x[q, 1] - x[q0, 1], box)
        dz = minimum_image(x[q, 2] - x[q0, 2], box)
        rel[q, 0], rel[q, 1], rel[q, 2] = dx, dy, dz
        lox, loy, loz = min(lox, dx), min(loy, dy), min(loz, dz)
        hix, hiy, hiz = max(hix, dx), max(hiy, dy), max(hiz, dz)
        sx += dx
        sy += dy
        sz += dz
    sx /= na
    sy /= na
    sz /= na
    b[B_MASS] = na * mass
    b[B_X] = x[q0, 0] + sx
    b[B_X + 1] = x[q0, 1] + sy
    b[B_X + 2] = x[q0, 2] + sz
    b[B_EXTENT] = max(hix - lox, max(hiy - loy, hiz - loz))
    vx, vy, vz = 0.0, 0.0, 0.0
    for a in range(na):
        q = idx[a]
        rel[q, 0] -= sx
        rel[q, 1] -= sy
        rel[q, 2] -= sz
        vx += v[q, 0]
        vy += v[q, 1]
        vz += v[q, 2]
    vx /= na
    vy /= na
    vz /= na
    lx, ly, lz = 0.0, 0.0, 0.0
    for a in range(na):
        q = idx[a]
        rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
        ux, uy, uz = v[q, 0] - vx, v[q, 1] - vy, v[q, 2] - vz
        lx += mass * (ry * uz - rz * uy) + ip * w[q, 0]
        ly += mass * (rz * ux - rx * uz) + ip * w[q, 1]
        lz += mass * (rx * uy - ry * ux) + ip * w[q, 2]
    b[B_V], b[B_V + 1], b[B_V + 2] = vx, vy, vz
    b[B_L], b[B_L + 1], b[B_L + 2] = lx, ly, lz
    _inertia(idx, rel, mass, ip, b)


@numba.extending.register_jitable(**LOOP)
def rigid_velocities(idx, rel, b, v, w):
    """Set the members' velocities to the rigid motion of body ``b``: Ω = I⁻¹L,
    v_q = V + Ω × r_q, w_q = Ω (``rel`` holds r_q). Returns Ω [1/T0]."""
    ox, oy, oz = solve_inertia(b[B_INERTIA : B_INERTIA + 6], b[B_L], b[B_L + 1], b[B_L + 2])
    for a in range(idx.shape[0]):
        q = idx[a]
        rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
        v[q, 0] = b[B_V] + (oy * rz - oz * ry)
        v[q, 1] = b[B_V + 1] + (oz * rx - ox * rz)
        v[q, 2] = b[B_V + 2] + (ox * ry - oy * rx)
        w[q, 0] = ox
        w[q, 1] = oy
        w[q, 2] = oz
    return ox, oy, oz


@numba.extending.register_jitable(**LOOP)
def body_step(idx, f, tau, mass, ip, dt, rel, b, x, v, w):
    """One particle step dt [T0] of the rigid body ``b`` (from :func:`body_moments`, with the
    offsets in ``rel``) under the member forces f [M0 L0/T0²] and torques τ [M0 L0²/T0²]
    (module docstring). Writes the members' new x, v, w (x unwrapped: X′ + r_q′) and updates
    ``rel`` and ``b`` to the new state."""
    fx, fy, fz = 0.0, 0.0, 0.0
    tx, ty, tz = 0.0, 0.0, 0.0
    for a in range(idx.shape[0]):
        q = idx[a]
        rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
        fx += f[q, 0]
        fy += f[q, 1]
        fz += f[q, 2]
        tx += ry * f[q, 2] - rz * f[q, 1] + tau[q, 0]
        ty += rz * f[q, 0] - rx * f[q, 2] + tau[q, 1]
        tz += rx * f[q, 1] - ry * f[q, 0] + tau[q, 2]
    inv_m = 1.0 / b[B_MASS]
    b[B_V] += dt * fx * inv_m
    b[B_V + 1] += dt * fy * inv_m
    b[B_V + 2] += dt * fz * inv_m
    b[B_L] += dt * tx
    b[B_L + 1] += dt * ty
    b[B_L + 2] += dt * tz
    ox, oy, oz = solve_inertia(b[B_INERTIA : B_INERTIA + 6], b[B_L], b[B_L + 1], b[B_L + 2])
    for c in range(3):
        b[B_X + c] += dt * b[B_V + c]
    for a in range(idx.shape[0]):
        q = idx[a]
        rx, ry, rz = rotate(rel[q, 0], rel[q, 1], rel[q, 2], ox * dt, oy * dt, oz * dt)
        rel[q, 0], rel[q, 1], rel[q, 2] = rx, ry, rz
        x[q, 0] = b[B_X] + rx
        x[q, 1] = b[B_X + 1] + ry
        x[q, 2] = b[B_X + 2] + rz
    _inertia(idx, rel, mass, ip, b)
    rigid_velocities(idx, rel, b, v, w)


@numba.extending.register_jitable(**LOOP)
def _mul6(a, b, out):
    # out = a b for 6×6 matrices (out distinct from a and b)
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for k in range(6):
                acc += a[i, k] * b[k, j]
            out[i, j] = acc


#: 6×6 work matrices of :func:`body_exact_flight` (three of them for :func:`drag_propagators`).
N_WORK = 9


@numba.extending.register_jitable(**LOOP)
def drag_propagators(k, dt, e, j1, j2, work):
    """For dy/dt = −K y + b with a constant 6×6 K [1/T0]: e = exp(−K dt),
    j1 = ∫₀^dt exp(−Kτ) dτ and j2 = ∫₀^dt (dt − τ) exp(−Kτ) dτ, so that
    y(dt) = e y(0) + j1 b and ∫₀^dt y = j1 y(0) + j2 b. ``work``: (≥ 3, 6, 6) scratch.

    Taylor series on dt/2^s with ‖K‖dt/2^s ≤ 1/2, then s doublings:
    e(2h) = e(h)², j1(2h) = j1(h) + e(h) j1(h), j2(2h) = j2(h) + h j1(h) + e(h) j2(h)."""
    norm = 0.0
    for r in range(6):
        row = 0.0
        for c in range(6):
            row += abs(k[r, c])
        norm = max(norm, row * dt)
    s = 0
    while norm > 0.5 and s < 60:
        norm *= 0.5
        s += 1
    h = dt / 2.0**s
    a, p, t = work[0], work[1], work[2]
    for r in range(6):
        for c in range(6):
            a[r, c] = -h * k[r, c]
            p[r, c] = 1.0 if r == c else 0.0  # A^n/n!
            e[r, c] = p[r, c]
            j1[r, c] = p[r, c]
            j2[r, c] = 0.5 * p[r, c]
    for n_ in range(1, 40):
        _mul6(p, a, t)
        big = 0.0
        f1 = 1.0 / (n_ + 1)
        f2 = 1.0 / ((n_ + 1) * (n_ + 2))
        for r in range(6):
            for c in range(6):
                pn = t[r, c] / n_
                p[r, c] = pn
                e[r, c] += pn
                j1[r, c] += pn * f1
                j2[r, c] += pn * f2
                big = max(big, abs(pn))
        if big < 1e-18:
            break
    for r in range(6):
        for c in range(6):
            j1[r, c] *= h
            j2[r, c] *= h * h
    for _ in range(s):
        _mul6(e, j2, t)
        for r in range(6):
            for c in range(6):
                j2[r, c] += h * j1[r, c] + t[r, c]
        _mul6(e, j1, t)
        for r in range(6):
            for c in range(6):
                j1[r, c] += t[r, c]
        _mul6(e, e, t)
        for r in range(6):
            for c in range(6):
                e[r, c] = t[r, c]
        h *= 2.0


@numba.extending.register_jitable(**LOOP)
def _body_drag_load(idx, rel, c_lin, held, um, uo, c_rot, g):
    # g = (Σ (c_q u_q + H_q), Σ r_q × (c_q u_q + H_q) + c_r Σ ω_q/2): the load of the linear
    # body equations (body_exact_flight); u_q from um, ω_q from uo
    for c in range(6):
        g[c] = 0.0
    for a in range(idx.shape[0]):
        q = idx[a]
        fx = c_lin[q] * um[q, 0] + held[q, 0]
        fy = c_lin[q] * um[q, 1] + held[q, 1]
        fz = c_lin[q] * um[q, 2] + held[q, 2]
        rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
        g[0] += fx
        g[1] += fy
        g[2] += fz
        g[3] += ry * fz - rz * fy + 0.5 * c_rot * uo[q, 3]
        g[4] += rz * fx - rx * fz + 0.5 * c_rot * uo[q, 4]
        g[5] += rx * fy - ry * fx + 0.5 * c_rot * uo[q, 5]


@numba.extending.register_jitable(**LOOP)
def body_exact_flight(
    idx, c_lin, held, uo, grad, taylor, c_rot, mass, ip, dt, rel, b, x, v, w, box, force_avg,
    work, vec, um,
):  # fmt: skip
    """The rigid body ``b`` (from :func:`body_moments`, offsets in ``rel``) across a whole fluid
    step dt [T0] in one step, exact for linear drag with its geometry frozen over the step.

    Member q feels c_q(u_q − v_q) + H_q with v_q = V + Ω × r_q: the linear drag c_q = 3πμd_p f_q
    [M0/T0] (seed Eq. 4a, start's crowding factor) and the rest H_q (lift, held at its start
    value); and the torque c_r(ω_q/2 − Ω) (seed Eq. 4b, c_r = πμd_p³). Summed about X this is
    the linear system 𝕄 dy/dt = g − R y for y = (V, Ω), 𝕄 = diag(M 1, I) and the symmetric
    resistance

        R = [[Σc_q 1, −P], [P, Σc_q(|r_q|²1 − r_q r_qᵀ) + A c_r 1]],   P = Σ c_q [r_q]×,

    solved exactly with :func:`drag_propagators` of K = 𝕄⁻¹R (c_q, H_q in ``c_lin``, ``held``;
    u_q, ω_q in ``uo``, ∇u_q in ``grad``). With ``taylor``, u_q is taken at the member's
    midpoint, u_q + ∇u_q·Δx_q/2 (Δx_q its displacement under the start's u), as for a single
    particle (:func:`dnsdem.dem.particle_step.exact_flights`). Then X moves by ∫V dt, the
    members rotate by θ = ∫Ω dt (Rodrigues), and every member takes the rigid motion of V(dt),
    Ω(dt). The members' mean fluid forces c_q(u_q − v̄_q) + H_q (v̄ from the step's mean V and
    Ω) enter ``force_avg``; they sum to M ΔV/dt, the body's momentum change. A single sphere
    gives the particle's exact flight. Scratch: ``work`` (``N_WORK``, 6, 6), ``vec`` (5, 6),
    ``um`` (n, 3) (u at the members, by particle index).
    """
    e, j1, j2, r, k, inv_i = work[0], work[1], work[2], work[3], work[4], work[5]
    y0, g, lo, y1, yi = vec[0], vec[1], vec[2], vec[3], vec[4]
    ia = b[B_INERTIA : B_INERTIA + 6]
    for c in range(3):
        ox, oy, oz = solve_inertia(ia, 1.0 * (c == 0), 1.0 * (c == 1), 1.0 * (c == 2))
        inv_i[0, c], inv_i[1, c], inv_i[2, c] = ox, oy, oz
    r[:, :] = 0.0
    na = idx.shape[0]
    for a in range(na):
        q = idx[a]
        cq = c_lin[q]
        rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
        r[0, 0] += cq
        # P = Σ c [r]×, [r]× = [[0, −rz, ry], [rz, 0, −rx], [−ry, rx, 0]]
        r[3, 1] -= cq * rz
        r[3, 2] += cq * ry
        r[4, 0] += cq * rz
        r[4, 2] -= cq * rx
        r[5, 0] -= cq * ry
        r[5, 1] += cq * rx
        rr = rx * rx + ry * ry + rz * rz
        r[3, 3] += cq * (rr - rx * rx)
        r[4, 4] += cq * (rr - ry * ry)
        r[5, 5] += cq * (rr - rz * rz)
        r[3, 4] -= cq * rx * ry
        r[3, 5] -= cq * rx * rz
        r[4, 5] -= cq * ry * rz
    r[1, 1] = r[0, 0]
    r[2, 2] = r[0, 0]
    for c in range(3, 6):
        r[c, c] += na * c_rot
    r[4, 3] = r[3, 4]
    r[5, 3] = r[3, 5]
    r[5, 4] = r[4, 5]
    for i3 in range(3):
        for j3 in range(3):
            r[i3, 3 + j3] = -r[3 + i3, j3]
    inv_m = 1.0 / b[B_MASS]
    for c in range(6):  # K = 𝕄⁻¹R
        for i3 in range(3):
            k[i3, c] = inv_m * r[i3, c]
            k[3 + i3, c] = inv_i[i3, 0] * r[3, c] + inv_i[i3, 1] * r[4, c] + inv_i[i3, 2] * r[5, c]
    drag_propagators(k, dt, e, j1, j2, work[6:9])
    y0[0], y0[1], y0[2] = b[B_V], b[B_V + 1], b[B_V + 2]
    y0[3], y0[4], y0[5] = solve_inertia(ia, b[B_L], b[B_L + 1], b[B_L + 2])
    for a in range(na):  # u at the members: the start's, then (taylor) the midpoint's
        for c in range(3):
            um[idx[a], c] = uo[idx[a], c]
    for passes in range(2 if taylor else 1):
        _body_drag_load(idx, rel, c_lin, held, um, uo, c_rot, g)
        for i3 in range(3):
            lo[i3] = inv_m * g[i3]
            lo[3 + i3] = inv_i[i3, 0] * g[3] + inv_i[i3, 1] * g[4] + inv_i[i3, 2] * g[5]
        for i6 in range(6):
            s1 = 0.0
            si = 0.0
            for j6 in range(6):
                s1 += e[i6, j6] * y0[j6] + j1[i6, j6] * lo[j6]
                si += j1[i6, j6] * y0[j6] + j2[i6, j6] * lo[j6]
            y1[i6] = s1
            yi[i6] = si
        if passes == 0 and taylor:
            for a in range(na):
                q = idx[a]
                rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
                hx = 0.5 * (yi[0] + (yi[4] * rz - yi[5] * ry))
                hy = 0.5 * (yi[1] + (yi[5] * rx - yi[3] * rz))
                hz = 0.5 * (yi[2] + (yi[3] * ry - yi[4] * rx))
                for c in range(3):
                    um[q, c] = (
                        uo[q, c] + grad[q, 3 * c] * hx + grad[q, 3 * c + 1] * hy
                        + grad[q, 3 * c + 2] * hz
                    )  # fmt: skip
    # mean member forces, from the step's mean V and Ω on the start's offsets
    inv_dt = 1.0 / dt
    mvx, mvy, mvz = yi[0] * inv_dt, yi[1] * inv_dt, yi[2] * inv_dt
    mox, moy, moz = yi[3] * inv_dt, yi[4] * inv_dt, yi[5] * inv_dt
    for a in range(na):
        q = idx[a]
        rx, ry, rz = rel[q, 0], rel[q, 1], rel[q, 2]
        force_avg[q, 0] += c_lin[q] * (um[q, 0] - mvx - (moy * rz - moz * ry)) + held[q, 0]
        force_avg[q, 1] += c_lin[q] * (um[q, 1] - mvy - (moz * rx - mox * rz)) + held[q, 1]
        force_avg[q, 2] += c_lin[q] * (um[q, 2] - mvz - (mox * ry - moy * rx)) + held[q, 2]
    for c in range(3):
        b[B_X + c] += yi[c]
        b[B_V + c] = y1[c]
    for a in range(na):
        q = idx[a]
        rx, ry, rz = rotate(rel[q, 0], rel[q, 1], rel[q, 2], yi[3], yi[4], yi[5])
        rel[q, 0], rel[q, 1], rel[q, 2] = rx, ry, rz
        x[q, 0] = (b[B_X] + rx) % box
        x[q, 1] = (b[B_X + 1] + ry) % box
        x[q, 2] = (b[B_X + 2] + rz) % box
        v[q, 0] = y1[0] + (y1[4] * rz - y1[5] * ry)
        v[q, 1] = y1[1] + (y1[5] * rx - y1[3] * rz)
        v[q, 2] = y1[2] + (y1[3] * ry - y1[4] * rx)
        w[q, 0] = y1[3]
        w[q, 1] = y1[4]
        w[q, 2] = y1[5]
    _inertia(idx, rel, mass, ip, b)


@numba.extending.register_jitable(**LOOP)
def touching_shift(dx, dy, dz, ux, uy, uz, distance, max_rewind):
    """Increase e of the separation d = x_j − x_i [L0] of an overlapping pair (|d| ≤ distance
    = 2r_p) that brings it to touching, |d + e| = distance.

    Preferred: rewind the relative translation u = V_j − V_i [U0] of the two bodies, e = −s u
    with the smallest s ≥ 0 [T0] of |d − s u| = distance, if the pair approaches (d·u < 0) and
    s ≤ ``max_rewind`` (the overlap arose from the translation within the step). Moving the bodies
    back along u in the centre-of-mass frame leaves their angular momentum about the common
    centre of mass unchanged. Otherwise (overlap from rotation, no approach): along the line of
    centres, e = (distance − |d|) n, which changes that angular momentum by μ e × u.

    Returns (ex, ey, ez) [L0]."""
    dd = dx * dx + dy * dy + dz * dz
    cc = dd - distance * distance
    if cc >= 0.0:
        return 0.0, 0.0, 0.0
    uu = ux * ux + uy * uy + uz * uz
    du = dx * ux + dy * uy + dz * uz
    if uu > 0.0 and du < 0.0:
        s = -cc / (math.sqrt(du * du - uu * cc) - du)
        if s <= max_rewind:
            return -s * ux, -s * uy, -s * uz
    r = math.sqrt(dd)
    if r > 0.0:
        g = (distance - r) / r
        return g * dx, g * dy, g * dz
    return distance, 0.0, 0.0


# --------------------------------------------------------------------------------------------
# Bodies as member lists: root = smallest member, nxt links the members in ascending order
@numba.extending.register_jitable
def bodies_from_bonds(pi, pj, contact, n, root, nxt, size):
    """Rigid bodies = connected components of the bonded pairs (``contact != 0``): root[q] =
    smallest member of q's body, nxt = member lists in ascending index order (−1 ends a list),
    size at the roots (outputs, int64 (n,))."""
    parent = np.arange(n)
    union_bonds(parent, pi, pj, contact)
    head = np.full(n, -1, np.int64)
    for q in range(n - 1, -1, -1):
        r = find(parent, q)
        nxt[q] = head[r]
        head[r] = q
    for q in range(n):
        size[q] = 0
    for q in range(n):
        root[q] = head[find(parent, q)]
        size[root[q]] += 1


@numba.extending.register_jitable(**LOOP)
def merge_bodies(ra, rb, root, nxt, size):
    """Merge the ascending member lists of the bodies with roots ra != rb; returns the new root."""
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


@numba.extending.register_jitable(**LOOP)
def _gather(r, nxt, buf, start):
    # members of the body with root r into buf[start:]; returns the end
    q = r
    e = start
    while q >= 0:
        buf[e] = q
        e += 1
        q = nxt[q]
    return e


@numba.extending.register_jitable(**LOOP)
def _bond(k, i, j, xt, vt, box, hist, contact, ev, nev, t, event_id):
    # bond the overlapping pair k = (i, j) at time t: a formation event with
    # v_cn = (v_i − v_j)·n; returns (nev, the minimum-image x_j − x_i)
    dx = minimum_image(xt[j, 0] - xt[i, 0], box)
    dy = minimum_image(xt[j, 1] - xt[i, 1], box)
    dz = minimum_image(xt[j, 2] - xt[i, 2], box)
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if r > 0.0:
        nx, ny, nz = dx / r, dy / r, dz / r
    else:
        nx, ny, nz = 1.0, 0.0, 0.0
    vcn = (vt[i, 0] - vt[j, 0]) * nx + (vt[i, 1] - vt[j, 1]) * ny + (vt[i, 2] - vt[j, 2]) * nz
    open_contact(contact, hist, k, t, vcn)
    hist[k, H_EVENT] = event_id
    return record_event(ev, nev, t, i, j, EVENT_FORMED, vcn, event_id), dx, dy, dz


@numba.extending.register_jitable(**LOOP)
def _move_to_touching(ra, rb, nxt, buf, xt, vt, dx, dy, dz, dist, dt_p):
    # move the bodies with roots ra, rb apart to touching along the pair (i, j) separation
    # (dx, dy, dz), split by mass so that their centre of mass stays put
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
    sx, sy, sz = touching_shift(
        dx, dy, dz, ubx / nbm - uax / na, uby / nbm - uay / na, ubz / nbm - uaz / na, dist, dt_p
    )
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


@numba.extending.register_jitable(**LOOP)
def gather_bodies(root, size, nxt, skip, members, start):
    """The members of every agglomerate (size > 1) whose root q has ``skip[q]`` false, body
    after body (each in ascending index order), into ``members``; ``start[b]`` is where body b
    begins and ``start[bodies]`` the end. Returns (bodies, members)."""
    e = 0
    b = 0
    for q in range(root.shape[0]):
        if root[q] == q and size[q] > 1 and not skip[q]:
            start[b] = e
            e = _gather(q, nxt, members, e)
            b += 1
    start[b] = e
    return b, e


#: An unbonded pair inside one body whose centres are farther apart than 2r_p (1 + this) at
#: the start of a fluid step cannot come to touch within it: rigid motion keeps the distance to
#: round-off (module docstring), so the pair does not stop its body from being free.
FREE_MARGIN = 1e-9


@numba.extending.register_jitable
def blocked_bodies(pi, pj, contact, x, root, box, dist):
    """Which bodies (flag at their root) have a member with an unbonded listed pair that could
    touch within the fluid step: every listed unbonded pair blocks both its bodies, except a
    pair inside one body farther apart than 2r_p (1 + ``FREE_MARGIN``), which keeps its
    distance (positions x [L0] at the step start, box [L0], dist = 2r_p [L0])."""
    n = x.shape[0]
    blocked = np.zeros(n, np.bool_)
    reach = dist * dist * (1.0 + FREE_MARGIN) ** 2
    for k in range(pi.shape[0]):
        if contact[k] != 0:
            continue
        i = pi[k]
        j = pj[k]
        if root[i] == root[j]:
            dx = minimum_image(x[j, 0] - x[i, 0], box)
            dy = minimum_image(x[j, 1] - x[i, 1], box)
            dz = minimum_image(x[j, 2] - x[i, 2], box)
            if dx * dx + dy * dy + dz * dz > reach:
                continue
        blocked[root[i]] = True
        blocked[root[j]] = True
    return blocked


@numba.extending.register_jitable
def split_free_bodies(blocked, root, nxt, size, fluid_rest, rest):
    """The agglomerates whose root is not ``blocked``, taken out of the particles with listed
    pairs (``fluid_rest``, ``rest``); returns them as :func:`free_bodies` does."""
    n = root.shape[0]
    all_members = np.empty(n, np.int64)
    all_start = np.empty(n // 2 + 1, np.int64)
    n_bodies, n_members = gather_bodies(root, size, nxt, blocked, all_members, all_start)
    members = all_members[:n_members].copy()
    start = all_start[: n_bodies + 1].copy()
    is_free = np.zeros(n, np.bool_)
    for a in range(n_members):
        is_free[members[a]] = True
    field, h, kcode, ksup, order, every, flight = fluid_rest
    return (
        (field, h, kcode, ksup, members, every, flight),
        start,
        (field, h, kcode, ksup, order[~is_free[order]], every, flight),
        rest[~is_free[rest]],
    )


@numba.extending.register_jitable
def free_bodies(pi, pj, contact, x, root, nxt, size, box, dist, fluid_rest, rest):
    """The free bodies of a fluid step: agglomerates none of whose members has an unbonded
    listed pair that could touch within the step (:func:`blocked_bodies`; the neighbour list
    holds every pair that can meet). Nothing can bond to them before the next neighbour list,
    so each can take all its particle steps back to back (:func:`free_body_steps`).

    Parameters: the pair list (``pi``, ``pj``, ``contact``), positions x [L0] at the step start,
    the member lists (:func:`bodies_from_bonds`), box [L0], dist = 2r_p [L0], and ``fluid_rest``,
    ``rest`` (the particles with listed pairs, as from
    :func:`dnsdem.dem.particle_step.isolated_flights`).

    Returns (``fluid`` tuple whose order entry holds the free bodies' members, body after body,
    each in ascending index order; the start of each body in it, (n_free + 1,); ``fluid_rest``
    and ``rest`` without those members).
    """
    blocked = blocked_bodies(pi, pj, contact, x, root, box, dist)
    return split_free_bodies(blocked, root, nxt, size, fluid_rest, rest)


@numba.extending.register_jitable
def free_body_steps(
    b0, b1, start, fluid_free, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box, dt_p,
    n_p, inv_m, inv_i, force_avg, mass, inertia, rel,
):  # fmt: skip
    """All n_p particle steps of the free bodies b0 … b1 − 1 of :func:`free_bodies`, one body
    after the other: per step the step opening of its members, :func:`body_moments`,
    :func:`body_step` and the commit, the arithmetic of the step-by-step loop in the same order
    (so the result is bit for bit that of the loop) on data that stays in cache. Returns
    ``ERR_EXTENT`` if a body's extent reaches half the box, else ``ERR_OK``."""
    order = fluid_free[4]
    every = fluid_free[5]
    ff, fm, xt, vt, wt = buf[1], buf[2], buf[3], buf[4], buf[5]
    row = np.empty(N_BODY)
    half = 0.5 * box
    for bb in range(b0, b1):
        lo = start[bb]
        hi = start[bb + 1]
        idx = order[lo:hi]
        for s in range(n_p):
            step_opening(
                lo, hi, fluid_free, fluid_on, saffman, magnus, taylor,
                fluid_on and s % every == 0, pf, x, v, w, buf, box, dt_p, n_p, inv_m, inv_i,
                force_avg,
            )  # fmt: skip
            body_moments(idx, x, v, w, mass, inertia, box, rel, row)
            if row[B_EXTENT] < half:
                body_step(idx, ff, fm, mass, inertia, dt_p, rel, row, xt, vt, wt)
            elif math.isfinite(row[B_EXTENT]):
                return ERR_EXTENT
            for a in range(lo, hi):
                commit_flight(order[a], xt, vt, wt, x, v, w, box)
    return ERR_OK


@numba.extending.register_jitable
def free_body_exact_flights(
    b0, b1, start, fluid_free, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box, dt,
    force_avg, mass, inertia, rel,
):  # fmt: skip
    """The free bodies b0 … b1 − 1 of :func:`free_bodies` across the fluid step dt [T0] in one
    :func:`body_exact_flight` each (with ``isolated_flight = "exact"``): u, ω (and ∇u) are
    interpolated at their members at the start and each member's force is split into linear
    drag and lift (:func:`dnsdem.dem.particle_step.linearised_fluid_forces`). Returns
    ``ERR_EXTENT`` if a body's extent reaches half the box, else ``ERR_OK``."""
    field, h, kcode, ksup, order, _every, _flight = fluid_free
    uo, ff, _fm, xt, vt, wt, cdrag, grad, _xr, _ur = buf
    c_rot = rotational_drag_coefficient(pf) if fluid_on else 0.0
    row = np.empty(N_BODY)
    work = np.empty((N_WORK, 6, 6))
    vec = np.empty((5, 6))
    um = np.empty((x.shape[0], 3))
    half = 0.5 * box
    if fluid_on:
        interpolate_chunk(field, x, order, start[b0], start[b1], h, kcode, ksup, uo, grad, taylor)
    linearised_fluid_forces(
        start[b0], start[b1], order, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box
    )  # fmt: skip
    for bb in range(b0, b1):
        idx = order[start[bb] : start[bb + 1]]
        body_moments(idx, x, v, w, mass, inertia, box, rel, row)
        if not (row[B_EXTENT] < half):
            if math.isfinite(row[B_EXTENT]):
                return ERR_EXTENT
            continue
        body_exact_flight(idx, cdrag, ff, uo, grad, taylor and fluid_on, c_rot, mass, inertia,
                          dt, rel, row, x, v, w, box, force_avg, work, vec, um)  # fmt: skip
        # the bond search of every particle step reads the trial state of every listed pair,
        # the free bodies' unbonded pairs inside themselves too: it is their final state
        for q in idx:
            for c in range(3):
                xt[q, c] = x[q, c]
                vt[q, c] = v[q, c]
                wt[q, c] = w[q, c]
    return ERR_OK


@functools.cache
def make_rigid_step_kernel(fluid_on: bool, saffman: bool, magnus: bool, free_at_once: bool = True):
    """Compile the fluid-step kernel of the ``"hit-and-stick"`` kind (rigid agglomerates).

    Same arguments and results as :func:`dnsdem.dem.integrator.make_fluid_step_kernel`
    (``n_sub``, ``flag_gap`` and ``min_steps`` are unused). With ``free_at_once`` (the default)
    and u, ω interpolated at every particle step (``interp_every`` = 1), the free bodies of
    :func:`free_bodies` first take the whole fluid step, one body after the other
    (:func:`free_body_steps`, bodies in parallel chunks); the result is bit for bit that of
    stepping them with everyone else (``free_at_once=False``). It pays there (×1.7 at one
    thread, ×1.1 at two, 20 000 doublets, ``benchmarks/bench_dem_rigid.py``); with u
    extrapolated between interpolations the step-by-step loop in index order is faster
    (×0.72–0.86 for the pre-pass), so it steps everyone. With the flight code
    ``FLIGHT_EXACT`` (``isolated_flight = "exact"``) the free bodies instead take the fluid
    step in one :func:`body_exact_flight` each (:func:`free_body_exact_flights`), at any
    ``interp_every``. Then, for the other particles with
    listed pairs and bodies, per particle step: the step opening of
    :mod:`dnsdem.dem.particle_step` (fluid force and free flight of every particle); a
    rigid-body step of every agglomerate (:func:`body_step`; bodies in parallel chunks, each
    summed over its members in ascending index order), overwriting its members' free flight;
    then the listed unbonded pairs whose spheres overlap (δ ≥ 0), in pair-list order, bond: a
    formation event at the end of the step with v_cn = (v_i − v_j)·n, and, for two different
    bodies, the move to touching (:func:`touching_shift`) and the merge into one rigid body
    conserving momentum and angular momentum. An overlap inside one body (the second contact
    of two bodies merged in the same step) only bonds. No dt_C sub-steps, roll-back, contact
    forces, breaks or lubrication. The run stops with ``ERR_EXTENT`` if an agglomerate's extent
    reaches half the box.
    """
    key = cache_key()

    @numba.njit(parallel=True, **JIT)
    def kernel(  # pragma: no cover - compiled
        state, fluid, pairs, model, steps, next_id, ev, force_avg, counters, n_threads
    ):
        x, v, w = state
        pc, pf, mass, inertia, box = model
        taylor, buf, inv_m, inv_i, nchunk = step_setup(x, fluid[5], mass, inertia, n_threads)
        if key < 0:  # never: ties the cached kernel to the package sources
            return 0, ERR_OK, next_id
        _uo, ff, fm, xt, vt, wt, _cd, _grad, _xr, _ur = buf
        pi, pj, contact, hist = pairs
        dt_p, n_p, t0 = steps[0], steps[1], steps[3]
        n = x.shape[0]
        m = pi.shape[0]
        rel = np.zeros((n, 3))
        root = np.empty(n, np.int64)
        nxt = np.empty(n, np.int64)
        size = np.empty(n, np.int64)
        bodies_from_bonds(pi, pj, contact, n, root, nxt, size)
        members = np.empty(n, np.int64)
        bstart = np.empty(n // 2 + 1, np.int64)
        bprop = np.empty((n // 2 + 1, N_BODY))
        bbad = np.zeros(n // 2 + 1, np.bool_)
        mbuf = np.empty(n, np.int64)
        merged = np.empty(N_BODY)
        nev = 0
        err = ERR_OK
        dist = 2.0 * pc[PRM_RADIUS]
        half = 0.5 * box
        cap = ev[0].shape[0]
        # --- particles without a listed pair: the whole fluid step at once -------------------
        fluid_rest, rest = isolated_flights(
            pi, pj, fluid, fluid_on, saffman, magnus, taylor, pf, x, v, w, buf, box, dt_p, n_p,
            inv_m, inv_i, force_avg, counters, n_threads,
        )  # fmt: skip
        # --- free bodies: the whole fluid step, one body after the other ---------------------
        done = np.zeros(n, np.bool_)
        exact = fluid[6] == FLIGHT_EXACT
        # stepwise, free bodies at once are measured slower where u is extrapolated
        if free_at_once and (exact or fluid[5] == 1):
            fluid_free, fstart, fluid_rest, rest = free_bodies(
                pi, pj, contact, x, root, nxt, size, box, dist, fluid_rest, rest
            )
            nfb = fstart.shape[0] - 1
            fch = max(1, min(n_threads, nfb // 64))
            ferr = np.zeros(fch, np.int64)
            for ch in numba.prange(fch):
                if exact:
                    ferr[ch] = free_body_exact_flights(
                        ch * nfb // fch, (ch + 1) * nfb // fch, fstart, fluid_free, fluid_on,
                        saffman, magnus, taylor, pf, x, v, w, buf, box, dt_p * n_p, force_avg,
                        mass, inertia, rel,
                    )  # fmt: skip
                else:
                    ferr[ch] = free_body_steps(
                        ch * nfb // fch, (ch + 1) * nfb // fch, fstart, fluid_free, fluid_on,
                        saffman, magnus, taylor, pf, x, v, w, buf, box, dt_p, n_p, inv_m,
                        inv_i, force_avg, mass, inertia, rel,
                    )  # fmt: skip
            for ch in range(fch):
                if ferr[ch] != ERR_OK:
                    err = ferr[ch]
            counters[0] += fstart[nfb] * n_p
            counters[4] += nfb * n_p
            for b in range(nfb):  # out of the step-by-step body search below
                done[fluid_free[4][fstart[b]]] = True
        n_rest = rest.shape[0]
        rch = max(1, min(nchunk, n_rest // 512))
        fluid_seq = in_index_order(fluid_rest, rest)
        for s in range(n_p):
            if err != ERR_OK:
                break
            t = t0 + s * dt_p
            # --- fluid forces; free flight of the particles with listed pairs ------------------
            fresh = fluid_on and s % fluid[5] == 0
            fl = fluid_rest if fresh else fluid_seq
            for ch in numba.prange(rch):
                step_opening(
                    ch * n_rest // rch, (ch + 1) * n_rest // rch, fl, fluid_on, saffman, magnus,
                    taylor, fresh, pf, x, v, w, buf, box, dt_p, n_p, inv_m, inv_i, force_avg,
                )  # fmt: skip
            # --- agglomerates move as rigid bodies (overwriting their members' free flight) ----
            nb, in_bodies = gather_bodies(root, size, nxt, done, members, bstart)
            nbc = max(1, min(n_threads, nb // 64))
            for ch in numba.prange(nbc):
                for bb in range(ch * nb // nbc, (ch + 1) * nb // nbc):
                    idx = members[bstart[bb] : bstart[bb + 1]]
                    row = bprop[bb]
                    body_moments(idx, x, v, w, mass, inertia, box, rel, row)
                    bbad[bb] = not (row[B_EXTENT] < half)
                    if not bbad[bb]:
                        body_step(idx, ff, fm, mass, inertia, dt_p, rel, row, xt, vt, wt)
            for bb in range(nb):
                if bbad[bb] and math.isfinite(bprop[bb, B_EXTENT]):
                    err = ERR_EXTENT
            if err != ERR_OK:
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
                if not (dx * dx + dy * dy + dz * dz <= dist * dist):
                    continue
                if nev >= cap:
                    err = ERR_OVERFLOW
                    break
                nev, dx, dy, dz = _bond(
                    k, i, j, xt, vt, box, hist, contact, ev, nev, t + dt_p, next_id
                )
                next_id += 1
                ra = root[i]
                rb = root[j]
                if ra == rb:
                    continue
                _move_to_touching(ra, rb, nxt, mbuf, xt, vt, dx, dy, dz, dist, dt_p)
                # one rigid motion with the members' total momentum and angular momentum
                rn = merge_bodies(ra, rb, root, nxt, size)
                en = _gather(rn, nxt, mbuf, 0)
                idx = mbuf[:en]
                body_moments(idx, xt, vt, wt, mass, inertia, box, rel, merged)
                if not (merged[B_EXTENT] < half):
                    err = ERR_EXTENT
                    break
                rigid_velocities(idx, rel, merged, vt, wt)
            if err != ERR_OK:
                break
            # --- commit ------------------------------------------------------------------------
            for ch in numba.prange(rch):
                for r in range(ch * n_rest // rch, (ch + 1) * n_rest // rch):
                    commit_flight(rest[r], xt, vt, wt, x, v, w, box)
            counters[0] += n_rest
            counters[1] += n_rest - in_bodies
            counters[4] += nb
        if err == ERR_OK:
            err = all_finite(x, v, w)
        return nev, err, next_id

    return kernel
