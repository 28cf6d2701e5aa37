"""Fluid forces and torques on a point particle (seed Eqs. 4, 5; ``docs/dem-models.md``).

* Stokes drag with the Di Felice crowding factor (seed Eqs. 4a, 5):
  F_drag = −3πμd_p(v − u)f, f = (1 − φ)^{1−ζ}, ζ = 3.7 − 0.65 exp[−(1.5 − log Re_p)²/2],
  Re_p = d_p|v − u|/ν. The seed writes ln; Di Felice (1994) uses log10 (``log_base``).
  Re_p → 0 gives ζ → 3.7.
* Rotational drag (seed Eq. 4b): M = −πμd_p³(Ω − ω/2).
* Saffman lift with the Mei (1992) correction: F_S = 1.615 μ d_p² ν^{−1/2} |ω|^{−1/2} C_M
  [(u − v) × ω], β = Re_ω/(2Re_p), Re_ω = |ω|d_p²/ν, C_M = (1 − 0.3314β^{1/2})e^{−Re_p/10}
  + 0.3314β^{1/2} for Re_p ≤ 40, 0.0524(βRe_p)^{1/2} above.
* Magnus lift (Rubinow & Keller 1961): F_M = πr_p³ρ_f (Ω − ω/2) × (v − u).

The scalar laws are plain ``math`` functions (``register_jitable``); the integrator compiles
them into its particle kernels, specialised on the lift switches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from smolagg._checks import choice, in_closed_interval, positive
from smolagg._jit import JIT, LOOP

__all__ = [
    "FluidForceModel",
    "crowding_factor",
    "di_felice_exponent",
    "fluid_force_torque",
    "fluid_force_torque_at",
    "fluid_forces",
    "linear_drag_coefficient",
    "mei_coefficient",
    "particle_fluid_force",
    "rotational_drag_coefficient",
]

(P_RADIUS, P_MU, P_NU, P_RHO_F, P_PHI, P_LOG10) = range(6)
N_P = 6


@numba.extending.register_jitable(**LOOP)
def di_felice_exponent(reynolds: float, log10: bool) -> float:
    """ζ = 3.7 − 0.65 exp[−(1.5 − log Re_p)²/2] [-] for Re_p ≥ 0 [-] (seed Eq. 5).

    ``log10`` selects Di Felice's log10; otherwise ln as printed in the seed. Re_p → 0: 3.7.
    """
    if not (reynolds > 0.0):
        return 3.7
    lg = math.log10(reynolds) if log10 else math.log(reynolds)
    return 3.7 - 0.65 * math.exp(-0.5 * (1.5 - lg) ** 2)


@numba.extending.register_jitable(**LOOP)
def crowding_factor(volume_fraction: float, reynolds: float, log10: bool) -> float:
    """Di Felice factor f = (1 − φ)^{1−ζ(Re_p)} [-]; φ ∈ [0, 1) [-], Re_p [-]. Seed Eq. (5)."""
    return (1.0 - volume_fraction) ** (1.0 - di_felice_exponent(reynolds, log10))


@numba.extending.register_jitable(**LOOP)
def mei_coefficient(re_p: float, re_omega: float) -> float:
    """Mei (1992) correction C_M(Re_p, Re_ω) of the Saffman lift [-]."""
    if not (re_p > 0.0):
        return 1.0
    beta = 0.5 * re_omega / re_p
    if re_p <= 40.0:
        sb = 0.3314 * math.sqrt(beta)
        return (1.0 - sb) * math.exp(-0.1 * re_p) + sb
    return 0.0524 * math.sqrt(beta * re_p)


@numba.extending.register_jitable(**LOOP)
def fluid_force_torque(p, saffman, magnus, rx, ry, rz, sx, sy, sz, ox, oy, oz):
    """Fluid force [M0 L0/T0²] and torque [M0 L0²/T0²] on one particle (seed Eqs. 4, 5, and the
    lifts of the module docstring): returns (F_x, F_y, F_z, M_x, M_y, M_z, f).

    p : packed coefficients (:meth:`FluidForceModel.pack`); saffman, magnus : switches;
    r = v − u : slip velocity [U0]; s = Ω − ω/2 : slip rotation [U0/L0]; ω : fluid vorticity at
    the particle [U0/L0]; f : the crowding factor used [-]. Scalars in and out: the kernels call
    it once per particle and step, with their arrays indexed in their own loops.
    """
    rp = p[P_RADIUS]
    d = 2.0 * rp
    mu = p[P_MU]
    nu = p[P_NU]
    rel = math.sqrt(rx * rx + ry * ry + rz * rz)
    re_p = d * rel / nu
    f = crowding_factor(p[P_PHI], re_p, p[P_LOG10] > 0.0)
    c = -3.0 * math.pi * mu * d * f
    fx, fy, fz = c * rx, c * ry, c * rz
    cr = -math.pi * mu * d * d * d
    if saffman:
        om = math.sqrt(ox * ox + oy * oy + oz * oz)
        if om > 0.0 and rel > 0.0:
            cm = mei_coefficient(re_p, om * d * d / nu)
            cs = 1.615 * mu * d * d / math.sqrt(nu * om) * cm
            # (u − v) × ω = −(r × ω)
            fx -= cs * (ry * oz - rz * oy)
            fy -= cs * (rz * ox - rx * oz)
            fz -= cs * (rx * oy - ry * ox)
    if magnus:
        cmg = math.pi * rp * rp * rp * p[P_RHO_F]
        fx += cmg * (sy * rz - sz * ry)
        fy += cmg * (sz * rx - sx * rz)
        fz += cmg * (sx * ry - sy * rx)
    return fx, fy, fz, cr * sx, cr * sy, cr * sz, f


@numba.extending.register_jitable(**LOOP)
def fluid_force_torque_at(p, saffman, magnus, v, w, uo, q):
    """:func:`fluid_force_torque` of particle q from its rows of v, w (n, 3) [U0, U0/L0] and
    uo (n, 6), the fluid velocity and vorticity at it: returns (F (3), M (3), f)."""
    ox, oy, oz = uo[q, 3], uo[q, 4], uo[q, 5]
    return fluid_force_torque(
        p, saffman, magnus, v[q, 0] - uo[q, 0], v[q, 1] - uo[q, 1], v[q, 2] - uo[q, 2],
        w[q, 0] - 0.5 * ox, w[q, 1] - 0.5 * oy, w[q, 2] - 0.5 * oz, ox, oy, oz,
    )  # fmt: skip


@numba.extending.register_jitable(**LOOP)
def particle_fluid_force(p, saffman, magnus, v, w, uo, q, force, torque):
    """Add the fluid force and torque on particle q to force[q], torque[q]
    (:func:`fluid_force_torque`).

    p : packed coefficients (:meth:`FluidForceModel.pack`); saffman, magnus : switches;
    v, w : (n, 3) particle velocity [U0] and angular velocity [U0/L0];
    uo : (n, 6) fluid velocity and vorticity at the particle; force, torque : (n, 3).
    Returns the crowding factor f used.
    """
    fx, fy, fz, tx, ty, tz, f = fluid_force_torque_at(p, saffman, magnus, v, w, uo, q)
    force[q, 0] += fx
    force[q, 1] += fy
    force[q, 2] += fz
    torque[q, 0] += tx
    torque[q, 1] += ty
    torque[q, 2] += tz
    return f


@numba.extending.register_jitable(**LOOP)
def linear_drag_coefficient(p, crowding):
    """3πμd_p f [M0/T0], the drag per slip velocity (seed Eq. 4a) at crowding factor f [-]."""
    return 6.0 * math.pi * p[P_MU] * p[P_RADIUS] * crowding


@numba.extending.register_jitable(**LOOP)
def rotational_drag_coefficient(p):
    """πμd_p³ [M0 L0²/T0], the torque per slip rotation rate (seed Eq. 4b)."""
    return math.pi * p[P_MU] * 8.0 * p[P_RADIUS] ** 3


@dataclass(frozen=True)
class FluidForceModel:
    """Fluid-force coefficients and switches (paper units).

    Parameters
    ----------
    radius : r_p [L0]; viscosity : μ [M0/(L0T0)] (paper 1e-3);
    fluid_density : ρ_f [M0/L0³] (paper 1);
    volume_fraction : φ of the crowding factor, global (paper 6.8e-4), in [0, 0.5];
    log_base : ``"ln"`` (seed) or ``"log10"`` (Di Felice 1994);
    saffman, magnus : lift switches (seed: both on).
    """

    radius: float = 0.01
    viscosity: float = 1.0e-3
    fluid_density: float = 1.0
    volume_fraction: float = 6.8e-4
    log_base: str = "ln"
    saffman: bool = True
    magnus: bool = True

    def __post_init__(self) -> None:
        positive("radius", self.radius)
        positive("viscosity", self.viscosity)
        positive("fluid_density", self.fluid_density)
        in_closed_interval("volume_fraction", self.volume_fraction, 0.0, 0.5)
        choice("log_base", self.log_base, ("ln", "log10"))

    @property
    def kinematic_viscosity(self) -> float:
        """ν = μ/ρ_f."""
        return self.viscosity / self.fluid_density

    def response_time(self, density: float) -> float:
        """Stokes response time τ_p = 2ρ_p r_p²/(9μ) [T0] for a particle density ρ_p."""
        return 2.0 * positive("density", density) * self.radius**2 / (9.0 * self.viscosity)

    def pack(self) -> np.ndarray:
        """Coefficient vector of :func:`particle_fluid_force`."""
        p = np.zeros(N_P)
        p[P_RADIUS] = self.radius
        p[P_MU] = self.viscosity
        p[P_NU] = self.kinematic_viscosity
        p[P_RHO_F] = self.fluid_density
        p[P_PHI] = self.volume_fraction
        p[P_LOG10] = 1.0 if self.log_base == "log10" else 0.0
        return p


@numba.njit(**JIT)
def _fluid_forces(p, saffman, magnus, v, w, uo, force, torque):  # pragma: no cover - compiled
    for q in range(v.shape[0]):
        particle_fluid_force(p, saffman, magnus, v, w, uo, q, force, torque)


def fluid_forces(
    model: FluidForceModel,
    velocity: np.ndarray,
    angular_velocity: np.ndarray,
    fluid_velocity: np.ndarray,
    fluid_vorticity: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Fluid force [M0 L0/T0²] and torque [M0 L0²/T0²] on each particle, arrays (n, 3).

    velocity v, angular_velocity Ω, fluid_velocity u(X) and fluid_vorticity ω(X): (n, 3).
    """
    v = np.ascontiguousarray(velocity, dtype=np.float64)
    w = np.ascontiguousarray(angular_velocity, dtype=np.float64)
    uo = np.ascontiguousarray(np.hstack([fluid_velocity, fluid_vorticity]), dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 3 or w.shape != v.shape or uo.shape != (v.shape[0], 6):
        raise ValueError("all inputs must have shape (n, 3)")
    force = np.zeros_like(v)
    torque = np.zeros_like(v)
    _fluid_forces(model.pack(), model.saffman, model.magnus, v, w, uo, force, torque)
    return force, torque
