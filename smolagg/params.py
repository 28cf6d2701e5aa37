"""Physical parameters in SI: fluid, particles, turbulence and the scene that combines them.

All classes are frozen dataclasses; every field carries its unit in ``field(metadata=...)``
(see :func:`units_of`), derived quantities are properties, and sweeps use
``dataclasses.replace``. Bad input raises ``ValueError`` naming the parameter and its range.
Unknown keywords raise ``ValueError`` too (see :func:`from_mapping`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

from smolagg import jkr
from smolagg._checks import in_open_interval, non_negative, positive
from smolagg.units import PAPER_UNITS, PaperUnits

T = TypeVar("T")


def _unit(u: str) -> dict[str, str]:
    return {"unit": u}


def units_of(obj_or_cls) -> dict[str, str]:
    """Map each field name of a parameter dataclass to its unit string."""
    return {f.name: f.metadata.get("unit", "") for f in dataclasses.fields(obj_or_cls)}


def from_mapping(cls: type[T], values: Mapping[str, Any]) -> T:
    """Build ``cls`` from a mapping, rejecting unknown keys with a ``ValueError``."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(
            f"unknown parameter(s) for {cls.__name__}: {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(names))}"
        )
    return cls(**values)


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Fluid:
    """Carrier fluid.

    Parameters
    ----------
    density : ρ_f [kg/m³]
    dynamic_viscosity : μ [Pa s]
    """

    density: float = field(default=1.0, metadata=_unit("kg/m^3"))
    dynamic_viscosity: float = field(default=1.0e-5, metadata=_unit("Pa s"))

    def __post_init__(self) -> None:
        positive("density", self.density, "kg/m^3")
        positive("dynamic_viscosity", self.dynamic_viscosity, "Pa s")

    @property
    def kinematic_viscosity(self) -> float:
        """ν = μ/ρ_f [m²/s]."""
        return self.dynamic_viscosity / self.density


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Particles:
    """Monodisperse primary particles and their contact properties.

    Parameters
    ----------
    radius : r_p [m]
    density : ρ_p [kg/m³]
    surface_energy : γ [J/m²] (the paper's γ; JKR work of adhesion is 2γ)
    youngs_modulus : E [Pa]. The paper does not give E; the default 100 MPa (E* = 1e6 in the
        paper's units) is the recommendation of ``dem-models.md`` §4.10: contacts are then
        resolved by dt_C = 6.25e-6 over the whole St/Ad matrix.
    poisson_ratio : σ [-], in (−1, 0.5). Default 0.3.
    damping : α [-], the normal damping coefficient of η_N (seed Eq. 6a text). Not given in the
        paper; default 0.2, the middle of the 0.1–0.3 used in the authors' group.
    friction : μ_f [-], sliding friction coefficient (seed: 0.3).
    rolling_angle : θ_crit [rad], critical rolling angle (seed: 0.01).
    """

    radius: float = field(default=10.0e-6, metadata=_unit("m"))
    density: float = field(default=80.0, metadata=_unit("kg/m^3"))
    surface_energy: float = field(default=0.4014, metadata=_unit("J/m^2"))
    youngs_modulus: float = field(default=1.0e8, metadata=_unit("Pa"))
    poisson_ratio: float = field(default=0.3, metadata=_unit("-"))
    damping: float = field(default=0.2, metadata=_unit("-"))
    friction: float = field(default=0.3, metadata=_unit("-"))
    rolling_angle: float = field(default=0.01, metadata=_unit("rad"))

    def __post_init__(self) -> None:
        positive("radius", self.radius, "m")
        positive("density", self.density, "kg/m^3")
        non_negative("surface_energy", self.surface_energy, "J/m^2")
        positive("youngs_modulus", self.youngs_modulus, "Pa")
        in_open_interval("poisson_ratio", self.poisson_ratio, -1.0, 0.5)
        non_negative("damping", self.damping)
        non_negative("friction", self.friction)
        non_negative("rolling_angle", self.rolling_angle, "rad")

    @property
    def diameter(self) -> float:
        """d_p = 2 r_p [m]."""
        return 2.0 * self.radius

    @property
    def mass(self) -> float:
        """m = (4/3)π ρ_p r_p³ [kg]."""
        return 4.0 / 3.0 * math.pi * self.density * self.radius**3

    @property
    def moment_of_inertia(self) -> float:
        """I = (2/5) m r_p² [kg m²]."""
        return 0.4 * self.mass * self.radius**2

    @property
    def reduced_radius(self) -> float:
        """R_ij = (1/r_i + 1/r_j)^-1 = r_p/2 for identical spheres [m]. Seed Eq. (6a) text."""
        return jkr.reduced_radius(self.radius, self.radius)

    @property
    def reduced_mass(self) -> float:
        """m_ij = m_i m_j/(m_i + m_j) = m/2 [kg] (the paper's "(m_i + m_j)^-1" is a misprint)."""
        return jkr.reduced_mass(self.mass, self.mass)

    @property
    def effective_modulus(self) -> float:
        """E_ij with 1/E_ij = (1 − σ²)/E + (1 − σ²)/E, i.e. E/(2(1 − σ²)) [Pa]."""
        e, nu = self.youngs_modulus, self.poisson_ratio
        return jkr.effective_modulus(e, nu, e, nu)

    @property
    def shear_modulus(self) -> float:
        """G = E/(2(1 + σ)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def pull_off_force(self) -> float:
        """F_C = 3πγR_ij [N]. Seed Eq. (6a) text."""
        return jkr.pull_off_force(self.surface_energy, self.reduced_radius)

    @property
    def equilibrium_contact_radius(self) -> float:
        """a_0 = (9πγR_ij²/E_ij)^(1/3) [m]. Seed Eq. (6a) text."""
        return jkr.equilibrium_contact_radius(
            self.surface_energy, self.reduced_radius, self.effective_modulus
        )

    @property
    def critical_overlap(self) -> float:
        """δ_C = a_0²/(2·6^(1/3) R_ij) [m]. Seed Eq. (7) text."""
        return jkr.critical_overlap(
            self.surface_energy, self.reduced_radius, self.effective_modulus
        )

    def adhesion_parameter(self, velocity: float) -> float:
        """Ad(U) = γ/(ρ_p U² r_p) [-] for a velocity scale U [m/s]. Seed Eqs. (9), (20)."""
        u = positive("velocity", velocity, "m/s")
        return self.surface_energy / (self.density * u**2 * self.radius)

    def collision_parameter(self, normal_velocity: float) -> float:
        """B = 2.24 (E_ij/(ρ_p v²))^(−1/3) (γ/(ρ_p v² r_p))^(5/6) [-]. Seed Eq. (19).

        Evaluated from its definition in the scaling of Eq. (17),
        B = 4 (a_0 E_ij/(6 m))^(1/2) δ_C/v with m the mass of one particle (η_N built on the
        reduced mass m/2), whose prefactor is the 2.24.
        """
        v = positive("normal_velocity", normal_velocity, "m/s")
        return jkr.collision_parameter(
            v, self.reduced_mass, self.reduced_radius, self.effective_modulus, self.surface_energy
        )


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Turbulence:
    """Homogeneous isotropic turbulence, by its dissipation rate, viscosity and rms velocity.

    Parameters
    ----------
    dissipation_rate : ε [m²/s³]
    kinematic_viscosity : ν [m²/s]
    u_rms : u′ [m/s], the rms of **one** velocity component
    integral_time : T_e [s], the large-eddy time used by the ZWW kernel (θ = 2.5τ_p/T_e).
        ``None`` (default) means T_e = u′²/ε (the Onishi/ZWW code convention); the paper's
        Table I gives T_e = 7.4 T0, which ``Turbulence.paper()`` sets explicitly.
    """

    dissipation_rate: float = field(metadata=_unit("m^2/s^3"))
    kinematic_viscosity: float = field(metadata=_unit("m^2/s"))
    u_rms: float = field(metadata=_unit("m/s"))
    integral_time: float | None = field(default=None, metadata=_unit("s"))

    def __post_init__(self) -> None:
        positive("dissipation_rate", self.dissipation_rate, "m^2/s^3")
        positive("kinematic_viscosity", self.kinematic_viscosity, "m^2/s")
        positive("u_rms", self.u_rms, "m/s")
        if self.integral_time is not None:
            positive("integral_time", self.integral_time, "s")

    @classmethod
    def from_re_lambda(
        cls,
        re_lambda: float,
        dissipation_rate: float,
        kinematic_viscosity: float,
        integral_time: float | None = None,
    ) -> Turbulence:
        """Build from Re_λ, ε and ν: u′² = Re_λ (νε/15)^(1/2) (from λ = u′(15ν/ε)^(1/2))."""
        re = positive("re_lambda", re_lambda)
        eps = positive("dissipation_rate", dissipation_rate, "m^2/s^3")
        nu = positive("kinematic_viscosity", kinematic_viscosity, "m^2/s")
        u2 = re * math.sqrt(nu * eps / 15.0)
        return cls(eps, nu, math.sqrt(u2), integral_time)

    @classmethod
    def paper(cls, units: PaperUnits = PAPER_UNITS) -> Turbulence:
        """Seed Table I: u′ = 0.28, ε = 0.0105, ν = 0.001, T_e = 7.4 (paper units) in SI."""
        return cls(
            dissipation_rate=units.to_si(0.0105, "dissipation_rate"),
            kinematic_viscosity=units.to_si(0.001, "kinematic_viscosity"),
            u_rms=units.to_si(0.28, "velocity"),
            integral_time=units.to_si(7.4, "time"),
        )

    @property
    def kolmogorov_length(self) -> float:
        """η = (ν³/ε)^(1/4) [m]."""
        return (self.kinematic_viscosity**3 / self.dissipation_rate) ** 0.25

    @property
    def kolmogorov_time(self) -> float:
        """τ_k = (ν/ε)^(1/2) [s]."""
        return math.sqrt(self.kinematic_viscosity / self.dissipation_rate)

    @property
    def kolmogorov_velocity(self) -> float:
        """v_k = (νε)^(1/4) [m/s]."""
        return (self.kinematic_viscosity * self.dissipation_rate) ** 0.25

    @property
    def taylor_microscale(self) -> float:
        """λ = u′(15ν/ε)^(1/2) [m]."""
        return self.u_rms * math.sqrt(15.0 * self.kinematic_viscosity / self.dissipation_rate)

    @property
    def re_lambda(self) -> float:
        """Re_λ = u′λ/ν [-]."""
        return self.u_rms * self.taylor_microscale / self.kinematic_viscosity

    @property
    def u_rms_sq_over_epsilon(self) -> float:
        """u′²/ε [s], the large-eddy time estimate used when ``integral_time`` is None."""
        return self.u_rms**2 / self.dissipation_rate

    @property
    def eddy_turnover_time(self) -> float:
        """T_e [s]: ``integral_time`` if given, else u′²/ε."""
        if self.integral_time is not None:
            return self.integral_time
        return self.u_rms_sq_over_epsilon

    @property
    def kinetic_energy(self) -> float:
        """q = (3/2) u′² [m²/s²]."""
        return 1.5 * self.u_rms**2


# --------------------------------------------------------------------------------------------
#: The paper's particle densities [kg/m³] and the Stokes numbers it quotes for them.
PAPER_STOKES_DENSITIES: dict[float, float] = {
    0.72: 10.0,
    2.9: 40.0,
    5.8: 80.0,
    12.0: 160.0,
    23.0: 320.0,
}
#: The paper's adhesion numbers.
PAPER_ADHESION_NUMBERS: tuple[float, ...] = (0.013, 1.3, 13.0, 64.0, 128.0, 256.0)
#: A Stokes number within this relative distance of a quoted one picks the paper's density.
PAPER_STOKES_MATCH = 0.03


def stokes_number(
    density: float, radius: float, dynamic_viscosity: float, kolmogorov_time: float
) -> float:
    """St_k = τ_p/τ_k = 2ρ_p r_p²/(9μ τ_k) [-] (Stokes drag; seed Sec. II) from ρ_p [kg/m³],
    r_p [m], μ [Pa s] and τ_k [s] (or the same quantities in any consistent units)."""
    return 2.0 * density * radius**2 / (9.0 * dynamic_viscosity * kolmogorov_time)


def density_for_stokes(
    stokes: float,
    radius: float,
    dynamic_viscosity: float,
    kolmogorov_time: float,
    *,
    paper_radius: float | None = None,
) -> float:
    """ρ_p [kg/m³] for a Kolmogorov Stokes number St_k [-]: the inverse of :func:`stokes_number`.

    With ``paper_radius`` given and ``radius`` equal to it, a St_k within
    :data:`PAPER_STOKES_MATCH` of one the paper quotes returns the paper's density (the quoted
    St_k are rounded: 5.8 stands for ρ_p = 80, St_k = 5.76)."""
    st = positive("St_k", stokes)
    if paper_radius is not None and abs(radius / paper_radius - 1.0) < 1e-12:
        for st_paper, rho in PAPER_STOKES_DENSITIES.items():
            if abs(st / st_paper - 1.0) <= PAPER_STOKES_MATCH:
                return rho
    return st * 9.0 * dynamic_viscosity * kolmogorov_time / (2.0 * radius**2)


@dataclass(frozen=True)
class Scene:
    """Particles in a fluid in turbulence, with the number concentration of primaries.

    Parameters
    ----------
    fluid, particles, turbulence : the components (the turbulence's ν must equal μ/ρ_f)
    number_density : n0 [1/m³], the primary-particle concentration. The paper's
        N = 40 000 in (2π L0)³ gives n0 = 161.3/L0³ = 1.613e11 m⁻³.
    """

    fluid: Fluid = field(default_factory=Fluid, metadata=_unit(""))
    particles: Particles = field(default_factory=Particles, metadata=_unit(""))
    turbulence: Turbulence = field(default_factory=Turbulence.paper, metadata=_unit(""))
    number_density: float = field(
        default=40000 / (2 * math.pi * 1e-3) ** 3, metadata=_unit("1/m^3")
    )

    def __post_init__(self) -> None:
        for name, cls in (("fluid", Fluid), ("particles", Particles), ("turbulence", Turbulence)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} must be a {cls.__name__}")
        positive("number_density", self.number_density, "1/m^3")
        nu_f = self.fluid.kinematic_viscosity
        nu_t = self.turbulence.kinematic_viscosity
        if abs(nu_f - nu_t) > 1e-9 * nu_f:
            raise ValueError(
                f"turbulence.kinematic_viscosity ({nu_t:g} m^2/s) must equal "
                f"fluid.dynamic_viscosity/fluid.density ({nu_f:g} m^2/s)"
            )

    # --- presets -----------------------------------------------------------------------------
    @classmethod
    def paper(
        cls,
        St_k: float | None = 5.8,
        Ad: float = 64.0,
        *,
        particle_density: float | None = None,
        units: PaperUnits = PAPER_UNITS,
        **particle_overrides: Any,
    ) -> Scene:
        """The seed paper's scene (Table I turbulence, r_p = 10 µm, ρ_f = 1, μ = 1e-5 Pa s,
        N = 40 000 in a (2π mm)³ box).

        ``St_k`` picks ρ_p: one of the paper's quoted values (0.72, 2.9, 5.8, 12, 23, matched to
        ±3 %) gives the paper's density (10, 40, 80, 160, 320 kg/m³), whose exact St_k is
        0.720, 2.88, 5.76, 11.5, 23.0; any other value is inverted exactly from
        St_k = 2ρ_p r_p²/(9μ τ_k). ``particle_density`` overrides both. ``Ad`` sets γ from
        Ad = γ/(ρ_p u′² r_p) (seed Eq. 9). Other ``Particles`` fields go in as keywords.
        """
        fluid = Fluid(density=units.fluid_density, dynamic_viscosity=1.0e-5)
        turb = Turbulence.paper(units)
        r_p = units.particle_radius
        if particle_density is not None:
            rho_p = positive("particle_density", particle_density, "kg/m^3")
        else:
            rho_p = density_for_stokes(
                St_k,
                r_p,
                fluid.dynamic_viscosity,
                turb.kolmogorov_time,
                paper_radius=units.particle_radius,
            )
        ad = non_negative("Ad", Ad)
        gamma = ad * rho_p * turb.u_rms**2 * r_p
        unknown = sorted(set(particle_overrides) - {f.name for f in dataclasses.fields(Particles)})
        if unknown or {"radius", "density", "surface_energy"} & set(particle_overrides):
            bad = unknown or sorted(
                {"radius", "density", "surface_energy"} & set(particle_overrides)
            )
            raise ValueError(
                f"unknown or fixed parameter(s) for Scene.paper: {', '.join(bad)}; "
                "radius, density and surface_energy follow from the preset, St_k and Ad"
            )
        particles = Particles(radius=r_p, density=rho_p, surface_energy=gamma, **particle_overrides)
        n0 = 40000 / (2.0 * math.pi * units.length) ** 3
        return cls(fluid=fluid, particles=particles, turbulence=turb, number_density=n0)

    def with_(self, **changes: Any) -> Scene:
        """``dataclasses.replace`` that also accepts particle, fluid and turbulence fields."""
        groups: dict[str, dict[str, Any]] = {"fluid": {}, "particles": {}, "turbulence": {}}
        top: dict[str, Any] = {}
        names = {g: {f.name for f in dataclasses.fields(getattr(self, g))} for g in groups}
        for key, value in changes.items():
            if key in ("fluid", "particles", "turbulence", "number_density"):
                top[key] = value
                continue
            owners = [g for g in groups if key in names[g]]
            if len(owners) != 1:
                raise ValueError(
                    f"unknown or ambiguous scene parameter {key!r}; prefix is not supported, "
                    "pass a replaced component instead"
                )
            groups[owners[0]][key] = value
        for g, ch in groups.items():
            if ch:
                top[g] = dataclasses.replace(top.get(g, getattr(self, g)), **ch)
        return dataclasses.replace(self, **top)

    # --- derived -----------------------------------------------------------------------------
    @property
    def particle_response_time(self) -> float:
        """τ_p = m/(6π r_p μ) = 2ρ_p r_p²/(9μ) [s] (seed Sec. II.B)."""
        p = self.particles
        return p.mass / (6.0 * math.pi * p.radius * self.fluid.dynamic_viscosity)

    @property
    def stokes(self) -> float:
        """St_k = τ_p/τ_k [-]."""
        return self.particle_response_time / self.turbulence.kolmogorov_time

    @property
    def adhesion(self) -> float:
        """Ad = γ/(ρ_p u′² r_p) [-]. Seed Eq. (9)."""
        return self.particles.adhesion_parameter(self.turbulence.u_rms)

    def adhesion_normal(self, mean_normal_velocity: float) -> float:
        """Ad_n = γ/(ρ_p ⟨v_cn⟩² r_p) [-] for a mean normal collision velocity [m/s].
        Seed Eq. (20)."""
        return self.particles.adhesion_parameter(mean_normal_velocity)

    def collision_parameter(self, normal_velocity: float) -> float:
        """B(v_cn) [-]. Seed Eq. (19)."""
        return self.particles.collision_parameter(normal_velocity)

    @property
    def volume_fraction(self) -> float:
        """φ = n0 (4/3)π r_p³ [-]."""
        return self.number_density * 4.0 / 3.0 * math.pi * self.particles.radius**3

    @property
    def saffman_turner_kernel(self) -> float:
        """Γ0 = (8πε/(15ν))^(1/2) (2r_p)³ [m³/s], the zero-inertia monomer kernel."""
        t = self.turbulence
        return (
            math.sqrt(8.0 * math.pi * t.dissipation_rate / (15.0 * t.kinematic_viscosity))
            * (2.0 * self.particles.radius) ** 3
        )

    @property
    def collision_time(self) -> float:
        """1/(n0 Γ0) [s], the Saffman–Turner monomer collision time."""
        return 1.0 / (self.number_density * self.saffman_turner_kernel)

    def summary(self) -> dict[str, float]:
        """The scene's main numbers in SI, for reports."""
        t, p = self.turbulence, self.particles
        return {
            "r_p [m]": p.radius,
            "rho_p [kg/m^3]": p.density,
            "gamma [J/m^2]": p.surface_energy,
            "E [Pa]": p.youngs_modulus,
            "poisson_ratio [-]": p.poisson_ratio,
            "alpha [-]": p.damping,
            "rho_f [kg/m^3]": self.fluid.density,
            "mu [Pa s]": self.fluid.dynamic_viscosity,
            "epsilon [m^2/s^3]": t.dissipation_rate,
            "nu [m^2/s]": t.kinematic_viscosity,
            "u' [m/s]": t.u_rms,
            "Re_lambda [-]": t.re_lambda,
            "eta [m]": t.kolmogorov_length,
            "tau_k [s]": t.kolmogorov_time,
            "T_e [s]": t.eddy_turnover_time,
            "tau_p [s]": self.particle_response_time,
            "St_k [-]": self.stokes,
            "Ad [-]": self.adhesion,
            "n0 [1/m^3]": self.number_density,
            "phi [-]": self.volume_fraction,
            "Gamma0 [m^3/s]": self.saffman_turner_kernel,
            "F_C [N]": p.pull_off_force,
            "a_0 [m]": p.equilibrium_contact_radius,
            "delta_C [m]": p.critical_overlap,
        }


# --------------------------------------------------------------------------------------------
#: Ranges of the sense checks of :func:`plausibility`: (low, high) for a warning, and the
#: bounds past which a value is an error (a result would be meaningless).
#: The ZWW kernel's DNS basis is St_k ≈ 0.1–10 at Re_λ up to ~75 (its accelerative term needs
#: Re_λ > ~21); the seed's DNS-DEM extends it to St_k = 23 at Re_λ = 93.
VALIDATED_STOKES: tuple[float, float] = (0.1, 25.0)
VALIDATED_RE_LAMBDA: tuple[float, float] = (21.0, 100.0)
#: The model's particle range (1–100 µm) with a factor-of-two margin [m].
PLAUSIBLE_RADIUS: tuple[float, float] = (0.5e-6, 200e-6)
#: Past this radius [m] the value is taken as a unit slip (an error).
RADIUS_ERROR: float = 1e-2
#: Particle density range of real materials (aerogels to osmium) [kg/m³]; past the error
#: bound no material exists.
PLAUSIBLE_DENSITY: tuple[float, float] = (5.0, 23000.0)
DENSITY_ERROR: float = 1e5
#: Volume fraction φ: above the first a warning (not ≪ 1), above the second an error (a
#: dense suspension: binary collisions of a dilute PBE are meaningless).
VOLUME_FRACTION_WARN: float = 1e-3
VOLUME_FRACTION_ERROR: float = 0.1


def plausibility(scene: Scene, *, errors_only: bool = False) -> list[str]:
    """Sense checks of a scene for the agglomeration model: messages naming the value and
    the range it left. With ``errors_only`` only the values that make a result meaningless
    (unit slips, φ ≥ 0.1, impossible densities); otherwise the warnings (a radius or density
    outside the model's range, φ not ≪ 1, St_k or Re_λ outside the validated range of the ZWW
    kernel, r_p/η > 1, likely unit slips of γ, ε or n0)."""
    p, t = scene.particles, scene.turbulence
    errors: list[str] = []
    notes: list[str] = []
    if p.radius > RADIUS_ERROR:
        errors.append(
            f"radius = {p.radius:g} m is larger than {RADIUS_ERROR:g} m: radii are in metres "
            f"(5 µm is 5e-6); the model is for [{PLAUSIBLE_RADIUS[0]:g}, "
            f"{PLAUSIBLE_RADIUS[1]:g}] m"
        )
    if p.density > DENSITY_ERROR:
        errors.append(
            f"density = {p.density:g} kg/m^3: no material is denser than {DENSITY_ERROR:g} kg/m^3"
            " (is it in g/m^3?)"
        )
    phi = scene.volume_fraction
    if phi >= VOLUME_FRACTION_ERROR and not errors:
        errors.append(
            f"volume fraction phi = n0 (4/3) pi r_p^3 = {phi:.3g} >= {VOLUME_FRACTION_ERROR:g}: "
            "a dense suspension, outside the dilute Smoluchowski model (check number_density "
            "[1/m^3] and radius [m])"
        )
    if errors_only:
        return errors
    lo, hi = PLAUSIBLE_RADIUS
    if not lo <= p.radius <= hi and p.radius <= RADIUS_ERROR:
        notes.append(
            f"radius = {p.radius:g} m is outside the model's range [{lo:g}, {hi:g}] m "
            "(1-100 µm primaries; Brownian motion and settling are not modelled)"
        )
    lo, hi = PLAUSIBLE_DENSITY
    if not lo <= p.density <= hi and p.density <= DENSITY_ERROR:
        notes.append(
            f"density = {p.density:g} kg/m^3 is outside [{lo:g}, {hi:g}] kg/m^3 of real "
            "particles (kg/m^3, not g/cm^3?)"
        )
    if VOLUME_FRACTION_WARN < phi < VOLUME_FRACTION_ERROR:
        notes.append(
            f"volume fraction phi = {phi:.3g} is not << 1 (above {VOLUME_FRACTION_WARN:g}): "
            "the dilute model neglects many-body effects"
        )
    st = scene.stokes
    lo, hi = VALIDATED_STOKES
    if not lo <= st <= hi:
        notes.append(f"St_k = {st:.3g} is outside the ZWW kernel's validated range [{lo}, {hi}]")
    re = t.re_lambda
    lo, hi = VALIDATED_RE_LAMBDA
    if not lo <= re <= hi:
        notes.append(
            f"Re_lambda = {re:.3g} is outside the ZWW kernel's validated range [{lo}, {hi}]"
        )
    ratio = p.radius / t.kolmogorov_length
    if ratio > 1.0 and p.radius <= RADIUS_ERROR:
        notes.append(
            f"r_p/eta = {ratio:.3g} > 1: the ZWW kernel assumes particles smaller than the "
            "Kolmogorov length"
        )
    if p.surface_energy > 10.0:
        notes.append(
            f"surface_energy = {p.surface_energy:g} J/m^2 is above 10 J/m^2 of any solid "
            "(mJ/m^2 given as J/m^2?)"
        )
    if not 1e-6 <= t.dissipation_rate <= 1e6:
        notes.append(
            f"dissipation_rate = {t.dissipation_rate:g} m^2/s^3 is outside [1e-6, 1e6] m^2/s^3"
        )
    if scene.number_density < 1e3:
        notes.append(
            f"number_density = {scene.number_density:g} 1/m^3 is tiny (per cm^3 given as per "
            "m^3? 1/cm^3 = 1e6 1/m^3)"
        )
    return notes
