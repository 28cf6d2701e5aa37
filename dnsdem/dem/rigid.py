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

All functions are plain ``math`` code (``register_jitable``): the integrator's rigid kernel
compiles them, the tests call them directly.
"""

from __future__ import annotations

import math

import numba

from dnsdem.dem.neighbors import minimum_image

__all__ = [
    "B_EXTENT",
    "B_INERTIA",
    "B_L",
    "B_MASS",
    "B_V",
    "B_X",
    "N_BODY",
    "body_moments",
    "body_step",
    "rigid_velocities",
    "rotate",
    "solve_inertia",
    "touching_shift",
]

#: Layout of a body vector: mass M (0), centre of mass X (1:4), velocity V (4:7), angular
#: momentum L about X (7:10), inertia tensor about X (10:16: xx, yy, zz, xy, xz, yz), largest
#: extent of the member centres along a box axis (16).
B_MASS, B_X, B_V, B_L, B_INERTIA, B_EXTENT = 0, 1, 4, 7, 10, 16
N_BODY = 17


@numba.extending.register_jitable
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


@numba.extending.register_jitable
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


@numba.extending.register_jitable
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


@numba.extending.register_jitable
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


@numba.extending.register_jitable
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


@numba.extending.register_jitable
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


@numba.extending.register_jitable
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
