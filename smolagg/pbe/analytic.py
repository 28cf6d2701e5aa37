"""Exact solutions of the Smoluchowski equation (seed Eq. 11) that every solver is tested
against: the constant, additive and product kernels from a monodisperse start (discrete
sizes), and the additive (Golovin) kernel from an exponential start (continuous sizes)."""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gammaln, xlogy

__all__ = [
    "additive_kernel_solution",
    "constant_kernel_solution",
    "golovin_solution",
    "product_kernel_solution",
]


def constant_kernel_solution(sizes: np.ndarray, tau: object, n0: float = 1.0) -> np.ndarray:
    """Exact n(A, t) [1/m³] of Eq. (11) with Γ = K, monodisperse start, τ = K n0 t:
    n(A)/n0 = (τ/2)^{A−1} / (1 + τ/2)^{A+1}. ``tau`` (…, 1) broadcasts against ``sizes``."""
    a = np.asarray(sizes, dtype=float)
    h = 0.5 * np.asarray(tau, dtype=float)
    return n0 * np.exp(xlogy(a - 1.0, h) - (a + 1.0) * np.log1p(h))


def additive_kernel_solution(sizes: np.ndarray, tau: float, n0: float = 1.0) -> np.ndarray:
    """Exact n(A, t) [1/m³] for Γ = b (i + j), monodisperse start, τ = b n0 t:
    n(A)/n0 = e^{−τ} (A T)^{A−1} e^{−A T} / A!, T = 1 − e^{−τ}."""
    a = np.asarray(sizes, dtype=float)
    big_t = -math.expm1(-tau)
    logn = -tau + xlogy(a - 1, a * big_t) - a * big_t - gammaln(a + 1)
    return n0 * np.exp(logn)


def product_kernel_solution(sizes: np.ndarray, tau: float, n0: float = 1.0) -> np.ndarray:
    """Exact n(A, t) [1/m³] for Γ = b i j, monodisperse start, τ = b n0 t < 1 (pre-gelation):
    n(A)/n0 = (A τ)^{A−1} e^{−A τ} / (A · A!)."""
    if not 0 <= tau < 1:
        raise ValueError(f"tau must be in [0, 1) (before gelation), got {tau!r}")
    a = np.asarray(sizes, dtype=float)
    if tau == 0:
        return n0 * (a == 1).astype(float)
    logn = (a - 1) * np.log(a * tau) - a * tau - np.log(a) - gammaln(a + 1)
    return n0 * np.exp(logn)


def golovin_solution(v: object, tau: float, n0: float = 1.0, v0: float = 1.0) -> np.ndarray:
    """Exact number density f(v, t) [1/(m³ · primary)] for Γ = b (u + v) from the exponential
    start f(v, 0) = (n0/v0) e^{−v/v0} (Golovin 1963; Scott 1968), τ = b n0 v0 t:
    f = n0 (1 − T)/(v √T) e^{−(1+T) v/v0} I₁(2√T v/v0), T = 1 − e^{−τ}."""
    from scipy.special import i1e

    vv = np.asarray(v, dtype=float)
    if tau <= 0:
        return n0 / v0 * np.exp(-vv / v0)
    big_t = -math.expm1(-tau)
    z = 2.0 * math.sqrt(big_t) * vv / v0
    # I1(z) = i1e(z) e^{z}: combine the exponentials for large v
    return n0 * (1 - big_t) / (vv * math.sqrt(big_t)) * i1e(z) * np.exp(z - (1 + big_t) * vv / v0)
