"""Pair contact physics in the LAMMPS-GRANULAR manner: the coefficients of the normal, damping,
sliding, twisting, rolling and lubrication sub-models (seed Eqs. 6–8, 10;
``docs/dem-models.md``, contact mechanics).

Each sub-model is a frozen dataclass that validates its own coefficients; :class:`ContactModel`
combines them for monodisperse spheres in the paper's units and packs the coefficients into one
float64 vector (``PRM_*`` indices) for the compiled pair law
:func:`dnsdem.dem.contact_laws.pair_interaction` (one function per sub-model). The JKR formulas
are **not** rewritten: they are compiled from :mod:`smolagg.jkr`, so the DEM and smolagg's
head-on integrator share them.

Conventions (pair i < j): n = (x_j − x_i)/|x_j − x_i|, overlap δ = 2r_p − |x_j − x_i| (> 0 in
compression), v_ij = v_i − v_j, approach rate δ̇ = v_ij·n. R = r_p/2, m_ij = m/2.

Contact kinds (``KINDS``):

* ``"jkr"``: JKR normal force P = 4F_C(â³ − â^{3/2}) with hysteresis — contact forms when δ ≥ 0
  first holds (force jumps to −(8/9)F_C) and breaks when δ < −δ_C (seed Eq. 7 text);
  damping η_N = 2α(m_ij a E_ij/3)^{1/2}; sliding, twisting and rolling spring–dashpot–sliders
  with the critical limits of seed Eq. (8) and the Luding/LAMMPS spring reset at the limit.
* ``"hit-and-stick"``: the strong-adhesion limit without contact mechanics. The DEM integrator
  does not call the pair law for this kind: spheres that touch (δ ≥ 0) bond for good and every
  agglomerate moves as one rigid body (:mod:`dnsdem.dem.rigid`; no dt_C, no contact forces, no
  breaks). Lubrication does not act (the approach is not resolved; the integrator rejects it
  enabled). In the pair law and :func:`dnsdem.dem.two_body.simulate_pair` the kind is the JKR
  bond that never breaks and never slips (no slider limits), kept as a two-body reference.
* ``"elastic"``: Hertz, non-adhesive (F_C = 0): P = 4E_ij a³/(3R) with a = (Rδ)^{1/2}, contact
  while δ > 0; the same damping; sliding/twisting limits with F_C = 0 (μ_f P); no rolling.
* ``"ghost"``: no force; a "contact" is an overlap (δ ≥ 0), logged for the collision statistics.

Reduced stiffness (``stiffness_scale`` λ, after Chen, Liu & Li 2019; ``docs/dem-models.md``,
reduced stiffness): E → λE with γ → λ^{2/5}γ keeps the collision parameter B (seed Eq. 19) and
hence the head-on outcome. F_C scales as λ^{2/5} and a_0 as λ^{−1/5}; the critical sliding force
and rolling torque (∝ F_C) are restored by λ^{−2/5}, the twisting torque (∝ aF_C) by λ^{−1/5},
so the limits equal those of the unscaled material.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from smolagg import jkr
from smolagg._checks import choice, in_open_interval, non_negative, positive
from smolagg.params import Scene
from smolagg.units import PAPER_UNITS, PaperUnits

__all__ = [
    "KINDS",
    "ContactModel",
    "Lubrication",
    "NormalDamping",
    "NormalElastic",
    "Rolling",
    "Sliding",
    "Twisting",
]

#: Contact kinds and their integer codes in the compiled code.
KINDS: dict[str, int] = {"jkr": 0, "hit-and-stick": 1, "elastic": 2, "ghost": 3}
KIND_JKR, KIND_STICK, KIND_ELASTIC, KIND_GHOST = 0, 1, 2, 3

# Packed coefficient vector.
(
    PRM_R,
    PRM_MIJ,
    PRM_EIJ,
    PRM_GIJ,
    PRM_FC,
    PRM_A0,
    PRM_DC,
    PRM_ALPHA,
    PRM_MU,
    PRM_THETA,
    PRM_TWIST_ARM,
    PRM_ETA_T_RATIO,
    PRM_ROLL_DAMP,
    PRM_LIMIT_F,
    PRM_LIMIT_T,
    PRM_LUB_MU,
    PRM_H_CUT,
    PRM_H_MIN,
    PRM_RADIUS,
    PRM_KT_FACTOR,
    PRM_LUB_IN_CONTACT,
) = range(21)
N_PRM = 21


# --------------------------------------------------------------------------------------------
# Sub-models
@dataclass(frozen=True)
class NormalElastic:
    """Normal elastic law: material constants of JKR (seed Eqs. 6a, 7) or Hertz.

    Parameters
    ----------
    youngs_modulus : E [M0/(L0 T0²)]; poisson_ratio : σ ∈ (−1, 0.5) [-];
    surface_energy : γ [M0/T0²] (≥ 0; must be > 0 for ``"jkr"``/``"hit-and-stick"``).
    """

    youngs_modulus: float
    poisson_ratio: float = 0.3
    surface_energy: float = 0.0

    def __post_init__(self) -> None:
        positive("youngs_modulus", self.youngs_modulus)
        in_open_interval("poisson_ratio", self.poisson_ratio, -1.0, 0.5)
        non_negative("surface_energy", self.surface_energy)

    @property
    def effective_modulus(self) -> float:
        """E_ij = E/(2(1 − σ²)) for identical spheres."""
        return jkr.effective_modulus(
            self.youngs_modulus, self.poisson_ratio, self.youngs_modulus, self.poisson_ratio
        )

    @property
    def effective_shear_modulus(self) -> float:
        """G_ij from 1/G_ij = 2(2 − σ)/G, G = E/(2(1 + σ)) (``docs/dem-models.md``)."""
        g = self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
        return g / (2.0 * (2.0 - self.poisson_ratio))


@dataclass(frozen=True)
class NormalDamping:
    """Normal dashpot η_N = 2α(m_ij a E_ij/3)^{1/2} (seed Eq. 6a text); α ≥ 0 [-]."""

    alpha: float = 0.2

    def __post_init__(self) -> None:
        non_negative("alpha", self.alpha)


@dataclass(frozen=True)
class Sliding:
    """Sliding spring–dashpot–slider (seed Eq. 6b, limit Eq. 8a).

    Parameters
    ----------
    friction : μ_f ≥ 0 [-] (seed 0.3)
    stiffness_factor : k_T = factor·G_ij·a; 8 (Mindlin no-slip; ``docs/dem-models.md``)
    damping_ratio : η_T = ratio·η_N; 1 (LAMMPS's attribution to Marshall)
    """

    friction: float = 0.3
    stiffness_factor: float = 8.0
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        non_negative("friction", self.friction)
        positive("stiffness_factor", self.stiffness_factor)
        non_negative("damping_ratio", self.damping_ratio)


@dataclass(frozen=True)
class Twisting:
    """Twisting spring–dashpot–slider (seed Eq. 6c): stiffness k_T a²/2, damping η_T a²/2,
    limit M_crit^T = arm·a·F_crit^S; arm = 3π/16 (seed Eq. 8b) > 0 [-]."""

    arm: float = 3.0 * math.pi / 16.0

    def __post_init__(self) -> None:
        positive("arm", self.arm)


@dataclass(frozen=True)
class Rolling:
    """Rolling spring–dashpot–slider (seed Eq. 6d, limit Eq. 8c): k_R = 4F_C â^{3/2},
    M_crit^R = k_R θ_crit R.

    Parameters
    ----------
    rolling_angle : θ_crit ≥ 0 [rad] (seed 0.01)
    damping : ``"critical"``: η_R = α R (m_ij k_R/R)^{1/2} (``docs/dem-models.md``);
        ``"none"``: η_R = 0
    """

    rolling_angle: float = 0.01
    damping: str = "critical"

    def __post_init__(self) -> None:
        non_negative("rolling_angle", self.rolling_angle)
        choice("damping", self.damping, ("critical", "none"))


@dataclass(frozen=True)
class Lubrication:
    """Squeeze-film force F_l = −(3πμr_p²/(2h)) dh/dt (seed Eq. 10), active for h < h_cut,
    with h clamped to h ≥ h_min (``docs/dem-models.md``, lubrication).

    Parameters
    ----------
    enabled : switch; viscosity : μ [M0/(L0 T0)] (paper 1e-3);
    cutoff_ratio : h_cut/r_p (seed 0.01); minimum_ratio : h_min/r_p (seed 2e-4)
    in_contact : also act while the pair is in contact, with h = h_min (one reading of the
        seed's "minimum h set at the instant of contact"). Default False: the force acts on the
        approach and after a break, not during contact. With True, the damping 6πμR²/h_min
        (0.24 in paper units, a third of critical for the JKR contact) captures even weakly
        adhesive collisions: at Ad = 1.3, St_k = 5.8 a head-on impact at v_cn = 0.3
        (B = 0.059) sticks, whereas the seed paper reports nearly non-adhesive behaviour at
        Ad = 1.3.
    """

    enabled: bool = True
    viscosity: float = 1.0e-3
    cutoff_ratio: float = 0.01
    minimum_ratio: float = 2.0e-4
    in_contact: bool = False

    def __post_init__(self) -> None:
        positive("viscosity", self.viscosity)
        positive("cutoff_ratio", self.cutoff_ratio)
        positive("minimum_ratio", self.minimum_ratio)
        if not self.minimum_ratio < self.cutoff_ratio:
            raise ValueError("minimum_ratio must be < cutoff_ratio")


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ContactModel:
    """Contact physics of identical spheres (paper units), combining the sub-models.

    Parameters
    ----------
    kind : one of :data:`KINDS`
    radius : r_p [L0]; density : ρ_p [M0/L0³]
    normal, damping, sliding, twisting, rolling, lubrication : sub-models
    stiffness_scale : λ ∈ (0, 1] (module docstring); 1 = the material as given
    """

    kind: str
    radius: float
    density: float
    normal: NormalElastic
    damping: NormalDamping = field(default_factory=NormalDamping)
    sliding: Sliding = field(default_factory=Sliding)
    twisting: Twisting = field(default_factory=Twisting)
    rolling: Rolling = field(default_factory=Rolling)
    lubrication: Lubrication = field(default_factory=Lubrication)
    stiffness_scale: float = 1.0

    def __post_init__(self) -> None:
        choice("kind", self.kind, KINDS)
        positive("radius", self.radius)
        positive("density", self.density)
        s = positive("stiffness_scale", self.stiffness_scale)
        if s > 1.0:
            raise ValueError(f"stiffness_scale must be in (0, 1], got {s}")
        if self.kind in ("jkr", "hit-and-stick") and self.normal.surface_energy <= 0.0:
            raise ValueError(f"normal.surface_energy must be > 0 for kind {self.kind!r}")

    @classmethod
    def from_scene(
        cls,
        scene: Scene,
        kind: str = "jkr",
        *,
        lubrication: bool = True,
        lubrication_in_contact: bool = False,
        stiffness_scale: float = 1.0,
        rolling_damping: str = "critical",
        units: PaperUnits = PAPER_UNITS,
    ) -> ContactModel:
        """The contact model of a :class:`smolagg.params.Scene` (SI) in the paper's units.

        Material values the paper omits come from the scene's ``Particles`` (defaults: E = 100
        MPa, σ = 0.3, α = 0.2; μ_f = 0.3 and θ_crit = 0.01 as the seed), converted with
        ``units.from_si``.
        """
        pt = scene.particles
        return cls(
            kind=kind,
            radius=units.from_si(pt.radius, "length"),
            density=units.from_si(pt.density, "density"),
            normal=NormalElastic(
                youngs_modulus=units.from_si(pt.youngs_modulus, "modulus"),
                poisson_ratio=pt.poisson_ratio,
                surface_energy=units.from_si(pt.surface_energy, "surface_energy"),
            ),
            damping=NormalDamping(pt.damping),
            sliding=Sliding(friction=pt.friction),
            rolling=Rolling(rolling_angle=pt.rolling_angle, damping=rolling_damping),
            lubrication=Lubrication(
                enabled=lubrication,
                viscosity=units.from_si(scene.fluid.dynamic_viscosity, "dynamic_viscosity"),
                in_contact=lubrication_in_contact,
            ),
            stiffness_scale=stiffness_scale,
        )

    # --- derived (with the stiffness scale applied) -----------------------------------------
    @property
    def mass(self) -> float:
        """m = (4/3)πρ_p r_p³."""
        return jkr.sphere_mass(self.density, self.radius)

    @property
    def moment_of_inertia(self) -> float:
        """I = (2/5) m r_p²."""
        return jkr.sphere_moment_of_inertia(self.mass, self.radius)

    @property
    def reduced_radius(self) -> float:
        """R = r_p/2."""
        return jkr.reduced_radius(self.radius, self.radius)

    @property
    def reduced_mass(self) -> float:
        """m_ij = m/2."""
        return jkr.reduced_mass(self.mass, self.mass)

    @property
    def effective_modulus(self) -> float:
        """λE_ij (the modulus the DEM integrates)."""
        return self.stiffness_scale * self.normal.effective_modulus

    @property
    def surface_energy(self) -> float:
        """λ^{2/5}γ (the surface energy the DEM integrates)."""
        return self.stiffness_scale**0.4 * self.normal.surface_energy

    @property
    def pull_off_force(self) -> float:
        """F_C = 3πγR (scaled γ); 0 for ``"elastic"``/``"ghost"``."""
        if self.kind in ("elastic", "ghost"):
            return 0.0
        return jkr.pull_off_force(self.surface_energy, self.reduced_radius)

    @property
    def critical_overlap(self) -> float:
        """δ_C (scaled material); 0 without adhesion."""
        if self.pull_off_force == 0.0:
            return 0.0
        return jkr.critical_overlap(
            self.surface_energy, self.reduced_radius, self.effective_modulus
        )

    def collision_parameter(self, normal_velocity: float) -> float:
        """B of seed Eq. (19) for an impact speed v_cn [U0] (unchanged by λ)."""
        v = positive("normal_velocity", normal_velocity)
        return jkr.collision_parameter(
            v, self.reduced_mass, self.reduced_radius, self.effective_modulus, self.surface_energy
        )

    def contact_time(self, normal_velocity: float) -> float:
        """Hertz contact duration t_c = 2.87(m_ij²/(R E_ij² v))^{1/5} [T0] at impact speed v."""
        v = positive("normal_velocity", normal_velocity)
        return jkr.hertz_contact_time(
            v, self.reduced_mass, self.reduced_radius, self.effective_modulus
        )

    @property
    def bond_period(self) -> float:
        """Small-oscillation period 2π(m_ij/k)^{1/2} [T0] of a JKR bond at zero load, with the
        stiffness k = dP/dδ = 1.8F_C/(6^{1/3}δ_C) there; ∞ without adhesion."""
        if self.critical_overlap == 0.0:
            return math.inf
        k = 1.8 * self.pull_off_force / (6.0 ** (1.0 / 3.0) * self.critical_overlap)
        return 2.0 * math.pi * math.sqrt(self.reduced_mass / k)

    def pack(self) -> np.ndarray:
        """The coefficient vector of the pair law (indices ``PRM_*``)."""
        p = np.zeros(N_PRM)
        lam = self.stiffness_scale
        p[PRM_R] = self.reduced_radius
        p[PRM_MIJ] = self.reduced_mass
        p[PRM_EIJ] = self.effective_modulus
        p[PRM_GIJ] = lam * self.normal.effective_shear_modulus
        p[PRM_FC] = self.pull_off_force
        if p[PRM_FC] > 0.0:
            p[PRM_A0] = jkr.equilibrium_contact_radius(
                self.surface_energy, self.reduced_radius, self.effective_modulus
            )
        p[PRM_DC] = self.critical_overlap
        p[PRM_ALPHA] = self.damping.alpha
        p[PRM_MU] = self.sliding.friction
        p[PRM_THETA] = self.rolling.rolling_angle
        p[PRM_TWIST_ARM] = self.twisting.arm
        p[PRM_ETA_T_RATIO] = self.sliding.damping_ratio
        p[PRM_ROLL_DAMP] = 1.0 if self.rolling.damping == "critical" else 0.0
        p[PRM_LIMIT_F] = lam**-0.4
        p[PRM_LIMIT_T] = lam**-0.2
        lub = self.lubrication
        p[PRM_LUB_MU] = lub.viscosity
        p[PRM_H_CUT] = lub.cutoff_ratio * self.radius
        p[PRM_H_MIN] = lub.minimum_ratio * self.radius
        p[PRM_RADIUS] = self.radius
        p[PRM_KT_FACTOR] = self.sliding.stiffness_factor
        p[PRM_LUB_IN_CONTACT] = 1.0 if lub.in_contact else 0.0
        return p

    @property
    def kind_code(self) -> int:
        """Integer code of :attr:`kind`."""
        return KINDS[self.kind]
