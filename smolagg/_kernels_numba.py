"""numba kernels for collision-kernel matrices: a loop over the pairs i ≤ j that calls the
very formulas of :mod:`smolagg.kernels` (compiled, not rewritten)."""

from __future__ import annotations

import math

import numba
import numpy as np

from smolagg.kernels import RHO12_AT_ONE, accelerative_core, rho12_core

_accel = numba.njit(cache=True)(accelerative_core)
_rho12 = numba.njit(cache=True)(rho12_core)


@numba.njit(cache=True)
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
