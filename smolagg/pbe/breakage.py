"""Breakage of agglomerates: an optional term of the discrete population balance beside Eq. (11).

Seed Eq. (11) lets agglomerates only grow; in the DNS-DEM at weak adhesion a third of the
bonds that a collision makes break again, nearly all of them when another particle hits the
agglomerate (``docs/pbe.md``, "Breakage"). Two binary mechanisms, each breaking one bond of
an agglomerate of A ≥ 2 primaries:

collision-induced
    a hit by an agglomerate of size l breaks a bond of the A-agglomerate at the rate constant
    B(A, l) [m³/s]; for a breakage efficiency β (the share of hits that break a bond),
    B = βΓ with Γ the collision kernel (without Θ) — :func:`collision_breakage_matrix`;
spontaneous
    each of the A − 1 bonds fails at the rate S [1/s] (the flow's drag on the agglomerate).

The rate at which an A-agglomerate loses a bond, and the population balance it adds, are

    r(A) = Σ_l B(A, l) n(l) + (A − 1) S   (A ≥ 2),   r(1) = 0,
    dn(i)/dt |_b = −r(i) n(i) + Σ_{A>i} (2/(A − 1)) r(A) n(A).

Fragments: the broken bond splits A into (s, A − s) with s uniform in 1 … A − 1, so a break
makes 2/(A − 1) fragments of each size below A and conserves mass (Σ_{i<A} i·2/(A − 1) = A).
That is exact for chains and for every doublet and triplet (the agglomerates that break at
weak adhesion); a branched tree sheds small fragments more often.

The functions below act on the scaled state of :mod:`smolagg.pbe.system` (u = n/n_s, time in
units of 1/(Γ_s n_s)); :class:`Breakage` holds the SI inputs and scales them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from smolagg._checks import in_closed_interval, non_negative
from smolagg.pbe.numba_kernels import breakage_apply

__all__ = [
    "Breakage",
    "ScaledBreakage",
    "breakage_rhs_reference",
    "breakage_terms_reference",
    "collision_breakage_matrix",
    "fragment_weights",
]


def collision_breakage_matrix(collision_kernel: np.ndarray, efficiency: float) -> np.ndarray:
    """B(A, l) = β Γ(A, l) [m³/s] for A ≥ 2 and 0 for A = 1 (a primary has no bond).

    ``collision_kernel`` is Γ [m³/s] (N, N) without the sticking probability; ``efficiency`` β
    is the share of the hits on an agglomerate that break one of its bonds, in [0, 1]."""
    beta = in_closed_interval("efficiency", efficiency, 0.0, 1.0)
    g = np.asarray(collision_kernel, dtype=float)
    if g.ndim != 2 or g.shape[0] != g.shape[1]:
        raise ValueError(f"collision_kernel must be a square (N, N) matrix, got shape {g.shape}")
    b = beta * g
    b[0, :] = 0.0
    return b


def fragment_weights(n: int) -> np.ndarray:
    """w(A) = 2/(A − 1): fragments of each size below A per break of an A-agglomerate
    (index 0 ↔ A = 1, where it is 0)."""
    a = np.arange(1.0, n + 1.0)
    w = np.zeros(n)
    w[1:] = 2.0 / (a[1:] - 1.0)
    return w


@dataclass(frozen=True, eq=False)
class Breakage:
    """The breakage inputs in SI.

    Parameters
    ----------
    collision : B(A, l) [m³/s], (N, N), row A = 1 ignored; None for no collision-induced breakage
    bond_rate : S [1/s], the spontaneous failure rate of one bond, ≥ 0
    """

    collision: np.ndarray | None = None
    bond_rate: float = 0.0

    def __post_init__(self) -> None:
        non_negative("bond_rate", self.bond_rate)
        if self.collision is not None:
            b = np.asarray(self.collision, dtype=float)
            if b.ndim != 2 or b.shape[0] != b.shape[1]:
                raise ValueError(
                    f"collision must be a square (N, N) matrix [m^3/s], got shape {b.shape}"
                )
            if not np.all(np.isfinite(b)) or np.any(b < 0):
                raise ValueError("collision must be finite and non-negative [m^3/s]")
            object.__setattr__(self, "collision", b)

    @property
    def active(self) -> bool:
        """Whether any bond can break."""
        has_hits = self.collision is not None and bool(np.any(self.collision[1:] > 0))
        return has_hits or self.bond_rate > 0

    def scaled(self, n: int, rate_scale: float, n_scale: float) -> ScaledBreakage:
        """The terms in the scaled variables of a system with N = ``n`` sizes, Γ_s
        = ``rate_scale`` [m³/s] and n_s = ``n_scale`` [1/m³]."""
        if self.collision is not None and self.collision.shape[0] != n:
            raise ValueError(
                f"collision must be ({n}, {n}) like the kernel, got {self.collision.shape}"
            )
        b = np.zeros((n, n)) if self.collision is None else self.collision / rate_scale
        b = np.ascontiguousarray(b)
        b[0, :] = 0.0
        return ScaledBreakage(b, self.bond_rate / (rate_scale * n_scale))


@dataclass(frozen=True, eq=False)
class ScaledBreakage:
    """The breakage terms on the scaled state: B/Γ_s and S/(Γ_s n_s)."""

    collision: np.ndarray
    bond_rate: float
    weights: np.ndarray = field(init=False, repr=False)
    bonds: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.collision.shape[0]
        object.__setattr__(self, "weights", fragment_weights(n))
        object.__setattr__(self, "bonds", np.arange(n, dtype=float))  # A − 1

    def rates(self, u: np.ndarray) -> np.ndarray:
        """r(A): bonds broken per A-agglomerate per unit scaled time (0 for A = 1)."""
        r = self.collision @ u + self.bond_rate * self.bonds
        r[0] = 0.0
        return r

    def add_rhs(self, u: np.ndarray, out: np.ndarray) -> None:
        """Add dn/dt|_b (scaled) to ``out`` (length N)."""
        breakage_apply(self.collision, self.bond_rate, self.weights, u, u, False, out)

    def add_jvp(self, u: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        """Add J_b v to ``out`` without forming J_b."""
        breakage_apply(self.collision, self.bond_rate, self.weights, u, v, True, out)

    def add_jacobian(self, u: np.ndarray, out: np.ndarray) -> None:
        """Add the dense J_b = (T − I) G to ``out`` (N, N), where G = ∂(r u)/∂u =
        diag(r) + diag(u) B and T sums rows A > i with the weights w(A); O(N²)."""
        g = u[:, None] * self.collision
        g[np.diag_indices_from(g)] += self.rates(u)
        wg = self.weights[:, None] * g
        above = np.cumsum(wg[::-1], axis=0)[::-1]
        out[:-1] += above[1:]
        out -= g

    def diagonal(self, u: np.ndarray) -> np.ndarray:
        """diag J_b: −r(i) − u(i)B(i, i) + Σ_{A>i} w(A) u(A) B(A, i)."""
        n = u.shape[0]
        p = self.weights * u
        d = -self.rates(u) - u * np.diag(self.collision)
        cols = np.arange(n)
        step = 512  # row blocks: no N×N temporaries for large N
        for r0 in range(0, n, step):
            rows = np.arange(r0, min(r0 + step, n))
            block = p[rows, None] * self.collision[rows] * (cols[None, :] < rows[:, None])
            d += block.sum(axis=0)
        return d


def breakage_terms_reference(
    scaled: ScaledBreakage, u: np.ndarray, v: np.ndarray | None = None
) -> np.ndarray:
    """The plain-numpy twin of the compiled breakage loop: the scaled rhs (``v`` None) or J_b v,
    as −g + Σ_{A>i} w(A) g(A) by matrix products and a reversed cumulative sum (tests)."""
    r = scaled.rates(u)
    if v is None:
        g = r * u
    else:
        dv = scaled.collision @ v
        dv[0] = 0.0
        g = r * v + u * dv
    above = np.cumsum((scaled.weights * g)[::-1])[::-1]  # Σ_{A≥i}
    out = -g
    out[:-1] += above[1:]
    return out


def breakage_rhs_reference(collision: np.ndarray, bond_rate: float, n: np.ndarray) -> np.ndarray:
    """dn/dt|_b [1/(m³ s)] by looping over every break and its fragments (plain reference)."""
    size = n.shape[0]
    out = np.zeros(size)
    for a in range(2, size + 1):
        rate = (float(collision[a - 1] @ n) + (a - 1) * bond_rate) * n[a - 1]
        out[a - 1] -= rate
        for s in range(1, a):  # the bond at position s: fragments s and a − s
            out[s - 1] += rate / (a - 1)
            out[a - s - 1] += rate / (a - 1)
    return out
