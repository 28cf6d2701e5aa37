"""numba kernels for collision-kernel matrices: a loop over the pairs i ≤ j that calls the
very formulas of :mod:`smolagg.kernels` (compiled, not rewritten)."""

from __future__ import annotations

import math

import numba
import numpy as np

from smolagg._jit import JIT
from smolagg.kernels import RHO12_AT_ONE, accelerative_core, rho12_core

_accel = numba.njit(**JIT)(accelerative_core)
_rho12 = numba.njit(**JIT)(rho12_core)


@numba.njit(**JIT)
def zww_matrix(
    radius, tau, g11, eddy_time, gamma_0, gamma_times_psi, accel_scale, shear_rate_sq, normalised
):
    """Γ(i, j) = 2πR²⟨|w_r|⟩g12 for all size pairs from per-size R_g [m], τ [s], g11 [-].

    ``shear_rate_sq`` = ε/(15ν) [1/s²]; ``accel_scale`` = F_A u′² [m²/s²]; ``gamma_0`` =
    0.183u′²/v_k²; ``normalised`` selects the g12 mode. Returns the (n, n) matrix [m³/s].
    """
    n = radius.size
    out = np.empty((n, n))
    c = math.sqrt(2.0 / math.pi)
    for i in range(n):
        th_i = 2.5 * tau[i] / eddy_time
        for j in range(i, n):
            th_j = 2.5 * tau[j] / eddy_time
            r = radius[i] + radius[j]
            acc = _accel(th_i, th_j, gamma_0, gamma_times_psi, accel_scale)
            w = c * math.sqrt(r * r * shear_rate_sq + acc)
            psi = max(tau[i] / tau[j], tau[j] / tau[i])
            rho = _rho12(psi)
            if normalised:
                rho = rho / RHO12_AT_ONE
            d = math.sqrt(max(g11[i] - 1.0, 0.0) * max(g11[j] - 1.0, 0.0))
            v = 2.0 * math.pi * r * r * w * (1.0 + rho * d)
            out[i, j] = v
            out[j, i] = v
    return out


@numba.njit(**JIT)
def table_lookup(log_table, log_st_grid, log_re_grid, i, j, log_st, log_re):
    """Bilinear interpolation of ``log_table`` (N, N, nS, nR) in (log St, log Re_λ) at sizes
    (i, j) (1-based); returns exp of the interpolated value. Points must lie inside the grid."""
    m = i.size
    out = np.empty(m)
    ns = log_st_grid.size
    nr = log_re_grid.size
    for p in range(m):
        ks = np.searchsorted(log_st_grid, log_st[p], side="right") - 1
        ks = min(max(ks, 0), ns - 2)
        kr = np.searchsorted(log_re_grid, log_re[p], side="right") - 1
        kr = min(max(kr, 0), nr - 2)
        ws = (log_st[p] - log_st_grid[ks]) / (log_st_grid[ks + 1] - log_st_grid[ks])
        wr = (log_re[p] - log_re_grid[kr]) / (log_re_grid[kr + 1] - log_re_grid[kr])
        a = i[p] - 1
        b = j[p] - 1
        f00 = log_table[a, b, ks, kr]
        f01 = log_table[a, b, ks, kr + 1]
        f10 = log_table[a, b, ks + 1, kr]
        f11 = log_table[a, b, ks + 1, kr + 1]
        v = (1.0 - ws) * ((1.0 - wr) * f00 + wr * f01) + ws * ((1.0 - wr) * f10 + wr * f11)
        out[p] = math.exp(v)
    return out
