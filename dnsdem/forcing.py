"""Lundgren linear forcing on the low-wavenumber band, energy held constant.

Seed §II.A.1 (refs. 29, 30); ``docs/dem-models.md``, fluid phase. In Fourier space
f̂_F(k) = A(t) û(k) for 0 < |k| < k_f (k_f = 5) and 0 otherwise, with the coefficient set every
step so that the kinetic energy relaxes to the target q0:

    A = [ε − Π_p + (q0 − q)/τ_r] / (2 q_f),

from the budget dq/dt = 2A q_f − ε + Π_p. Here q_f = Σ_{0<|k|<k_f} |û|²/2 is the forced-band
energy, ε = 2ν Σ k²|û|²/2 the dissipation and Π_p = ⟨u·f_P⟩ the power of the particle force.

Forcing target (measured at 128³, ``dnsdem/data/README.md``): the paper's band |k| < 5 with
q0 = 0.1176 (u′ = 0.28) gives ε ≈ 0.013–0.014, 20–30 % above Table I; the default band
|k| < 3.5 with q0 = 0.113 reproduces u′, ε, Re_λ, η and τ_k of Table I within 4 %
(``dnsdem/data/table1_N128.json``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from smolagg._checks import positive


def lundgren_coefficient(
    eps: float, particle_power: float, q: float, q_forced: float, q0: float, tau_r: float
) -> float:
    """Forcing coefficient A = [ε − Π_p + (q0 − q)/τ_r]/(2 q_f) [1/time].

    Parameters
    ----------
    eps : float
        Dissipation rate ε [L²/T³].
    particle_power : float
        Π_p = ⟨u·f_P⟩ [L²/T³] (0 without particles).
    q, q_forced : float
        Kinetic energy and its part in the forced band [L²/T²].
    q0 : float
        Target kinetic energy [L²/T²].
    tau_r : float
        Relaxation time [T] (``math.inf`` for none).
    """
    if q_forced <= 0.0:
        return 0.0
    return (eps - particle_power + (q0 - q) / tau_r) / (2.0 * q_forced)


@dataclass(frozen=True)
class LundgrenForcing:
    """Band-limited linear forcing that holds q at ``q0``.

    Parameters
    ----------
    q0 : float
        Target kinetic energy q0 = (3/2)u′² [nondim]. Default 0.113 (u′ = 0.2745), the
        measured target that reproduces Table I at 128³ with k_f = 3.5 (1.5·0.28² = 0.1176
        gives ε 7 % high).
    k_f : float
        Forced band 0 < |k| < k_f. Default 3.5 (measured); the seed's |k| < 5 gives ε 20–30 %
        above Table I.
    tau_r : float
        Relaxation time τ_r of the energy error [nondim]; default 10 Δt_F = 0.05.
    """

    q0: float = field(default=0.113, metadata={"unit": "L0^2/T0^2"})
    k_f: float = 3.5
    tau_r: float = field(default=0.05, metadata={"unit": "T0"})

    def __post_init__(self) -> None:
        positive("q0", self.q0)
        positive("k_f", self.k_f)
        if not (self.tau_r == math.inf or self.tau_r > 0.0):
            raise ValueError(f"tau_r must be in (0, inf], got {self.tau_r!r}")

    @property
    def kf2(self) -> float:
        """k_f²: modes with 0 < |k|² < k_f² are forced."""
        return self.k_f**2

    def coefficient(self, eps: float, particle_power: float, q: float, q_forced: float) -> float:
        """A(t) for the current budget; see :func:`lundgren_coefficient`."""
        return lundgren_coefficient(eps, particle_power, q, q_forced, self.q0, self.tau_r)
