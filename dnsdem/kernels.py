"""Fused numba kernels of the pseudospectral step (the element-wise work between the FFTs).

Each kernel is one pass over the local block, parallel over the first (x or k_x) axis with
``prange``. Reductions are written per x-plane into a ``partial`` array and summed afterwards
in a fixed order, so results are bit-identical run to run for any thread count.
Plain numpy twins live in :mod:`dnsdem.reference`; tests compare the two.

Conventions: spectral arrays are (comp, k_x, k_y, k_z) complex128, real arrays (comp, x, y, z)
float64; ``kx, ky, kz`` are the local integer wavenumbers; ``keep_x, keep_y, keep_z`` the
per-axis dealiasing masks and ``k2max`` the spherical limit (∞ for the cubic 2/3 rule);
``ex, ey, ez`` the per-axis factors of the integrating factor exp(−ν|k|²Δt)
= ex[k_x]·ey[k_y]·ez[k_z]; ``wz`` the Parseval weight of each k_z plane.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from smolagg._jit import JIT


@nb.njit(parallel=True, **JIT)
def velocity_vorticity_spectra(uh, kx, ky, kz, out6):  # pragma: no cover - compiled
    """out6[0:3] = û and out6[3:6] = ω̂ = i k × û (inputs of the 6 inverse FFTs)."""
    nx, ny, nz = uh.shape[1], uh.shape[2], uh.shape[3]
    for i in nb.prange(nx):
        a = kx[i]
        for j in range(ny):
            b = ky[j]
            for m in range(nz):
                c = kz[m]
                u = uh[0, i, j, m]
                v = uh[1, i, j, m]
                w = uh[2, i, j, m]
                out6[0, i, j, m] = u
                out6[1, i, j, m] = v
                out6[2, i, j, m] = w
                out6[3, i, j, m] = 1j * (b * w - c * v)
                out6[4, i, j, m] = 1j * (c * u - a * w)
                out6[5, i, j, m] = 1j * (a * v - b * u)


@nb.njit(parallel=True, **JIT)
def cross_product(f6, out3, partial):  # pragma: no cover - compiled
    """out3 = u × ω in physical space from f6 = (u, ω); partial[i, 1] = max_x-plane Σ|u_i|.

    partial[i, 0] (particle power) is set to 0.
    """
    nx, ny, nz = f6.shape[1], f6.shape[2], f6.shape[3]
    for i in nb.prange(nx):
        umax = 0.0
        for j in range(ny):
            for m in range(nz):
                u = f6[0, i, j, m]
                v = f6[1, i, j, m]
                w = f6[2, i, j, m]
                ox = f6[3, i, j, m]
                oy = f6[4, i, j, m]
                oz = f6[5, i, j, m]
                out3[0, i, j, m] = v * oz - w * oy
                out3[1, i, j, m] = w * ox - u * oz
                out3[2, i, j, m] = u * oy - v * ox
                s = abs(u) + abs(v) + abs(w)
                if s > umax:
                    umax = s
        partial[i, 0] = 0.0
        partial[i, 1] = umax


@nb.njit(parallel=True, **JIT)
def cross_product_force(f6, fp, out3, partial):  # pragma: no cover - compiled
    """out3 = u × ω + f_P; partial[i, 0] = Σ_plane u·f_P (power), partial[i, 1] = max Σ|u_i|."""
    nx, ny, nz = f6.shape[1], f6.shape[2], f6.shape[3]
    for i in nb.prange(nx):
        umax = 0.0
        power = 0.0
        for j in range(ny):
            for m in range(nz):
                u = f6[0, i, j, m]
                v = f6[1, i, j, m]
                w = f6[2, i, j, m]
                ox = f6[3, i, j, m]
                oy = f6[4, i, j, m]
                oz = f6[5, i, j, m]
                fx = fp[0, i, j, m]
                fy = fp[1, i, j, m]
                fz = fp[2, i, j, m]
                out3[0, i, j, m] = v * oz - w * oy + fx
                out3[1, i, j, m] = w * ox - u * oz + fy
                out3[2, i, j, m] = u * oy - v * ox + fz
                power += u * fx + v * fy + w * fz
                s = abs(u) + abs(v) + abs(w)
                if s > umax:
                    umax = s
        partial[i, 0] = power
        partial[i, 1] = umax


@nb.njit(parallel=True, **JIT)
def ab2_update(
    uh,
    nl,
    nprev,
    kx,
    ky,
    kz,
    keep_x,
    keep_y,
    keep_z,
    k2max,
    ex,
    ey,
    ez,
    wz,
    scale,
    A,
    kf2,
    dt,
    first,
    out6,
    partial,
):  # pragma: no cover - compiled
    """One integrating-factor AB2 step, in place, fused with the next step's ω̂.

    With N̂ = P(k)·(scale·nl) + A û [0 < |k|² < kf2] and E = exp(−ν|k|²Δt):
    û ← E û + (Δt/2)(3E N̂ − E² N̂_prev)  (``first``: û ← E(û + Δt N̂), forward Euler);
    N̂_prev ← N̂. Also writes out6 = (û, i k × û) of the new field and, per k_x plane,
    partial[i] = (q, q_f, Σ k²|û|²/2) of the new field (Parseval-weighted).

    Modes outside the dealiasing mask and k = 0 are zero in out6. In ``uh`` and ``nprev``
    they are assumed zero already (the solver keeps them so) and are not touched: skipping
    them saves ~70 % of the writes with the 2/3 rule.
    """
    nx, ny, nz = uh.shape[1], uh.shape[2], uh.shape[3]
    half_dt = 0.5 * dt
    for i in nb.prange(nx):
        q = 0.0
        qf = 0.0
        ens = 0.0
        if not keep_x[i]:
            for d in range(6):
                for j in range(ny):
                    for m in range(nz):
                        out6[d, i, j, m] = 0.0
            partial[i, 0] = 0.0
            partial[i, 1] = 0.0
            partial[i, 2] = 0.0
            continue
        a = kx[i]
        for j in range(ny):
            b = ky[j]
            if not keep_y[j]:
                for d in range(6):
                    for m in range(nz):
                        out6[d, i, j, m] = 0.0
                continue
            for m in range(nz):
                c = kz[m]
                k2 = a * a + b * b + c * c
                if not keep_z[m] or k2 >= k2max or k2 == 0.0:
                    for d in range(6):
                        out6[d, i, j, m] = 0.0
                    continue
                n0 = scale * nl[0, i, j, m]
                n1 = scale * nl[1, i, j, m]
                n2 = scale * nl[2, i, j, m]
                kn = (a * n0 + b * n1 + c * n2) / k2
                n0 -= a * kn
                n1 -= b * kn
                n2 -= c * kn
                u0 = uh[0, i, j, m]
                u1 = uh[1, i, j, m]
                u2 = uh[2, i, j, m]
                if k2 < kf2:
                    n0 += A * u0
                    n1 += A * u1
                    n2 += A * u2
                e = ex[i] * ey[j] * ez[m]
                if first:
                    u0 = e * (u0 + dt * n0)
                    u1 = e * (u1 + dt * n1)
                    u2 = e * (u2 + dt * n2)
                else:
                    e2 = e * e
                    u0 = e * u0 + half_dt * (3.0 * e * n0 - e2 * nprev[0, i, j, m])
                    u1 = e * u1 + half_dt * (3.0 * e * n1 - e2 * nprev[1, i, j, m])
                    u2 = e * u2 + half_dt * (3.0 * e * n2 - e2 * nprev[2, i, j, m])
                nprev[0, i, j, m] = n0
                nprev[1, i, j, m] = n1
                nprev[2, i, j, m] = n2
                uh[0, i, j, m] = u0
                uh[1, i, j, m] = u1
                uh[2, i, j, m] = u2
                out6[0, i, j, m] = u0
                out6[1, i, j, m] = u1
                out6[2, i, j, m] = u2
                out6[3, i, j, m] = 1j * (b * u2 - c * u1)
                out6[4, i, j, m] = 1j * (c * u0 - a * u2)
                out6[5, i, j, m] = 1j * (a * u1 - b * u0)
                en = (
                    0.5
                    * wz[m]
                    * (
                        u0.real * u0.real
                        + u0.imag * u0.imag
                        + u1.real * u1.real
                        + u1.imag * u1.imag
                        + u2.real * u2.real
                        + u2.imag * u2.imag
                    )
                )
                q += en
                if k2 < kf2:
                    qf += en
                ens += k2 * en
        partial[i, 0] = q
        partial[i, 1] = qf
        partial[i, 2] = ens


@nb.njit(parallel=True, **JIT)
def projected_rhs(
    uh, nl, kx, ky, kz, keep_x, keep_y, keep_z, k2max, scale, A, kf2, nu, out
):  # pragma: no cover - compiled
    """Full right-hand side dû/dt = P(k)·(scale·nl) + A û [|k|² < kf2] − ν|k|² û (masked)."""
    nx, ny, nz = uh.shape[1], uh.shape[2], uh.shape[3]
    for i in nb.prange(nx):
        a = kx[i]
        for j in range(ny):
            b = ky[j]
            for m in range(nz):
                c = kz[m]
                k2 = a * a + b * b + c * c
                if not (keep_x[i] and keep_y[j] and keep_z[m]) or k2 >= k2max or k2 == 0.0:
                    for d in range(3):
                        out[d, i, j, m] = 0.0
                    continue
                n0 = scale * nl[0, i, j, m]
                n1 = scale * nl[1, i, j, m]
                n2 = scale * nl[2, i, j, m]
                kn = (a * n0 + b * n1 + c * n2) / k2
                n0 -= a * kn
                n1 -= b * kn
                n2 -= c * kn
                f = -nu * k2
                if k2 < kf2:
                    f += A
                out[0, i, j, m] = n0 + f * uh[0, i, j, m]
                out[1, i, j, m] = n1 + f * uh[1, i, j, m]
                out[2, i, j, m] = n2 + f * uh[2, i, j, m]


@nb.njit(parallel=True, **JIT)
def spectral_energies(uh, kx, ky, kz, wz, kf2, partial):  # pragma: no cover - compiled
    """partial[i] = (q, q_f, Σ k²|û|²/2) of the k_x plane i (Parseval-weighted)."""
    nx, ny, nz = uh.shape[1], uh.shape[2], uh.shape[3]
    for i in nb.prange(nx):
        a = kx[i]
        q = 0.0
        qf = 0.0
        ens = 0.0
        for j in range(ny):
            b = ky[j]
            for m in range(nz):
                c = kz[m]
                k2 = a * a + b * b + c * c
                en = 0.0
                for d in range(3):
                    z = uh[d, i, j, m]
                    en += z.real * z.real + z.imag * z.imag
                en *= 0.5 * wz[m]
                q += en
                if k2 < kf2 and k2 > 0.0:
                    qf += en
                ens += k2 * en
        partial[i, 0] = q
        partial[i, 1] = qf
        partial[i, 2] = ens


def reduce_partial(partial: np.ndarray) -> np.ndarray:
    """Sum per-plane partials in a fixed order (deterministic for any thread count)."""
    return partial.sum(axis=0)
