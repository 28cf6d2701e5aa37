"""Scenes of the DNS-DEM: a TOML file naming the physics a run needs (``docs/dem-models.md``).

A scene has five tables; every key is optional (defaults below) and an unknown table or key is
an error::

    [scene]       name, St_k, Ad, n_particles, radius, seed, t_end, output_every,
                  checkpoint_seconds
    [physics]     coupling ("one-way" | "two-way"), lift, lubrication, lubrication_in_contact,
                  contact ("jkr" | "hit-and-stick" | "elastic" | "ghost"), stiffness_scale,
                  motion ("inertial" | "tracer")
                  (hit-and-stick: rigid agglomerates, no lubrication; tracer: ghosts that move
                  with the fluid; see PhysicsSection)
    [material]    youngs_modulus, poisson_ratio, damping, friction, rolling_angle,
                  rolling_damping ("critical" | "none"), log_base ("ln" | "log10")
    [fluid]       N, mode ("dynamic" | "frozen"), spinup_steps, average_steps, threads,
                  compute_spinup, u_rms
    [numerics]    dt_fluid, dt_particle, dt_collision, kernel ("roma3" | "peskin4"),
                  v_max, flag_gap_ratio, min_contact_steps, stick_time, interpolate_every,
                  isolated_flight ("substeps" | "exact"),
                  settled_agglomerates ("auto" | "soft" | "rigid"), settle_speed, soft_every

Units are the seed paper's (L0 = 1 mm, U0 = 10 m/s, M0 = ρ_f L0³). Material defaults are
those of :class:`smolagg.params.Particles` converted with :data:`smolagg.units.PAPER_UNITS`
(E = 100 MPa → 1e6, σ = 0.3, α = 0.2, μ_f = 0.3, θ_crit = 0.01): the paper gives μ_f and
θ_crit, but not E, σ or α (``docs/dem-models.md``, units). The particle density follows
from St_k, τ_p = 2ρ_p r_p²/(9μ) = St_k τ_k with τ_k = 0.3086 (Table I, ε = 0.0105), except
that the paper's quoted St_k (0.72, 2.9, 5.8, 12, 23) map to its densities (10, 40, 80, 160,
320) at r_p = 0.01; γ = Ad ρ_p u′² r_p (seed Eq. 9) with u′ = 0.28 (Table I).

**Presets** (:func:`preset`): ``paper-St<St>-Ad<Ad>`` for the paper matrix at 128³ with 40 000
particles of r_p = 0.01, and ``lean64-…``/``lean32-…`` at 64³/32³. The lean variants keep the
volume fraction φ = 4πN r_p³/(3V) and St_k: the radius doubles per halving of the grid (so d_p/Δx
= 0.41 as in the paper), N drops by 8, and ρ_p by 4. Then n0Γ0 = (N/V)(8π/15)^{1/2}(2r_p)³/τ_k =
(6φ/π)(8π/15)^{1/2}/τ_k is unchanged: the agglomeration time 1/(n0Γ0) stays that of the paper
for the same turbulence (the coarser grids resolve less of it; their spin-up sets ε and τ_k).
The mass loading ρ_pφ drops by 4 per halving, so two-way coupling is weaker in the lean scenes.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dnsdem.statistics import TABLE_I
from smolagg._checks import choice, in_open_interval, non_negative, positive
from smolagg.params import (
    PAPER_ADHESION_NUMBERS,
    PAPER_STOKES_DENSITIES,
    Particles,
    density_for_stokes,
    stokes_number,
)
from smolagg.units import PAPER_UNITS

__all__ = [
    "PAPER_ADHESION",
    "PAPER_STOKES",
    "FluidSection",
    "MaterialSection",
    "NumericsSection",
    "PhysicsSection",
    "SceneConfig",
    "SceneSection",
    "check_settled_agglomerates",
    "load_scene",
    "parse_scene",
    "preset",
    "preset_names",
    "settled_stepping",
]

#: Table I values used to set ρ_p and γ (paper units): τ_k = (ν/ε)^{1/2}, u′, ν.
TAU_K = math.sqrt(TABLE_I["nu"] / TABLE_I["eps"])
U_RMS = TABLE_I["u_rms"]
VISCOSITY = TABLE_I["nu"]
PAPER_STOKES: tuple[float, ...] = tuple(PAPER_STOKES_DENSITIES)
PAPER_ADHESION: tuple[float, ...] = PAPER_ADHESION_NUMBERS

_DEFAULT_PARTICLES = Particles()
#: How an isolated particle crosses a fluid step (the index is the kernels' code).
ISOLATED_FLIGHTS = ("substeps", "exact")
#: How an agglomerate of soft contacts that is free and settled crosses a fluid step.
SETTLED_AGGLOMERATES = ("auto", "soft", "rigid")
#: Contacts whose settled agglomerates may cross a fluid step as rigid bodies.
SOFT_CONTACTS = ("jkr", "elastic")


def check_settled_agglomerates(settled: str, contact: str, isolated_flight: str) -> None:
    """Raise ValueError unless ``settled_agglomerates`` fits the contact and the isolated
    flight: ``"rigid"`` needs soft contacts (``"jkr"``, ``"elastic"``) and the exact flight."""
    choice("settled_agglomerates", settled, SETTLED_AGGLOMERATES)
    if settled != "rigid":
        return
    if contact not in SOFT_CONTACTS:
        raise ValueError(
            "settled_agglomerates = 'rigid' applies to soft contacts ('jkr', 'elastic'), not to "
            f"contact = {contact!r}"
        )
    if isolated_flight != "exact":
        raise ValueError("settled_agglomerates = 'rigid' needs isolated_flight = 'exact'")


def settled_stepping(settled: str, contact: str, isolated_flight: str) -> str:
    """How settled agglomerates step, ``"soft"`` or ``"rigid"``, for ``settled_agglomerates =
    settled``: ``"auto"`` is ``"rigid"`` where the rigid crossing applies (soft contacts with
    the exact isolated flight) and ``"soft"`` elsewhere; an explicit value is checked by
    :func:`check_settled_agglomerates` and kept."""
    check_settled_agglomerates(settled, contact, isolated_flight)
    if settled == "auto":
        return "rigid" if contact in SOFT_CONTACTS and isolated_flight == "exact" else "soft"
    return settled


@dataclass(frozen=True)
class SceneSection:
    """[scene]: name; St_k, Ad [-]; n_particles; radius r_p [L0]; seed; t_end [T0]; output_every
    [T0] (snapshots of agglomerates); checkpoint_seconds [s of wall time]."""

    name: str = "scene"
    St_k: float = 5.8
    Ad: float = 64.0
    n_particles: int = 40_000
    radius: float = 0.01
    seed: int = 1
    t_end: float = 20.0
    output_every: float = 1.0
    checkpoint_seconds: float = 600.0

    def __post_init__(self) -> None:
        positive("St_k", self.St_k)
        non_negative("Ad", self.Ad)
        _integer("n_particles", self.n_particles, 1)
        positive("radius", self.radius)
        _integer("seed", self.seed, 0)
        positive("t_end", self.t_end)
        positive("output_every", self.output_every)
        positive("checkpoint_seconds", self.checkpoint_seconds)

    @property
    def density(self) -> float:
        """ρ_p [M0/L0³] from St_k (module docstring)."""
        return density_for_stokes(self.St_k, self.radius, VISCOSITY, TAU_K, paper_radius=0.01)

    @property
    def surface_energy(self) -> float:
        """γ = Ad ρ_p u′² r_p [M0/T0²] (seed Eq. 9)."""
        return self.Ad * self.density * U_RMS**2 * self.radius


#: The physics switches a tracer scene must have (PhysicsSection).
TRACER_PHYSICS: dict[str, Any] = {
    "contact": "ghost",
    "coupling": "one-way",
    "lift": False,
    "lubrication": False,
    "lubrication_in_contact": False,
}


@dataclass(frozen=True)
class PhysicsSection:
    """[physics]: the switches; see :mod:`dnsdem.dem.contact` for the contact kinds and for
    ``lubrication_in_contact`` (:class:`dnsdem.dem.contact.Lubrication`, default off).

    ``contact = "hit-and-stick"`` moves bonded particles as rigid agglomerates and does not
    resolve the approach of a pair (:mod:`dnsdem.dem.rigid`), so lubrication does not act:
    ``lubrication`` and ``lubrication_in_contact`` must be false. In a TOML table or a preset
    override that omits ``lubrication``, :func:`parse_scene` sets it to false for this kind.

    ``motion = "tracer"`` replaces the particle equations by dX/dt = u(X) (the St_k → 0 limit,
    :mod:`dnsdem.dem.tracers`): tracers are counted as ghosts, exert no force and feel no lift
    or lubrication, so the scene must have ``contact = "ghost"``, ``coupling = "one-way"`` and
    ``lift``, ``lubrication`` false; :func:`parse_scene` sets the omitted ones. St_k and Ad of
    the [scene] table do not act on tracers.
    """

    coupling: str = "two-way"
    lift: bool = True
    lubrication: bool = True
    lubrication_in_contact: bool = False
    contact: str = "jkr"
    stiffness_scale: float = 1.0
    motion: str = "inertial"

    def __post_init__(self) -> None:
        choice("coupling", self.coupling, ("one-way", "two-way"))
        choice("motion", self.motion, ("inertial", "tracer"))
        if self.motion == "tracer":
            wrong = [
                f"{k} = {getattr(self, k)!r}"
                for k, ok in TRACER_PHYSICS.items()
                if getattr(self, k) != ok
            ]
            if wrong:
                raise ValueError(
                    "motion = 'tracer' needs contact = 'ghost', coupling = 'one-way', lift, "
                    f"lubrication and lubrication_in_contact false; got {', '.join(wrong)}"
                )
        _bool("lift", self.lift)
        _bool("lubrication", self.lubrication)
        _bool("lubrication_in_contact", self.lubrication_in_contact)
        choice("contact", self.contact, ("jkr", "hit-and-stick", "elastic", "ghost"))
        if self.contact == "hit-and-stick" and (self.lubrication or self.lubrication_in_contact):
            raise ValueError(
                "lubrication and lubrication_in_contact must be false for contact = "
                "'hit-and-stick' (rigid agglomerates: the approach of a pair is not resolved)"
            )
        s = positive("stiffness_scale", self.stiffness_scale)
        if s > 1.0:
            raise ValueError(f"stiffness_scale must be in (0, 1], got {s}")


@dataclass(frozen=True)
class MaterialSection:
    """[material]: E [M0/(L0T0²)], σ, α, μ_f, θ_crit [rad], rolling damping, Di Felice log."""

    youngs_modulus: float = PAPER_UNITS.from_si(_DEFAULT_PARTICLES.youngs_modulus, "modulus")
    poisson_ratio: float = _DEFAULT_PARTICLES.poisson_ratio
    damping: float = _DEFAULT_PARTICLES.damping
    friction: float = _DEFAULT_PARTICLES.friction
    rolling_angle: float = _DEFAULT_PARTICLES.rolling_angle
    rolling_damping: str = "critical"
    log_base: str = "ln"

    def __post_init__(self) -> None:
        positive("youngs_modulus", self.youngs_modulus)
        in_open_interval("poisson_ratio", self.poisson_ratio, -1.0, 0.5)
        non_negative("damping", self.damping)
        non_negative("friction", self.friction)
        non_negative("rolling_angle", self.rolling_angle)
        choice("rolling_damping", self.rolling_damping, ("critical", "none"))
        choice("log_base", self.log_base, ("ln", "log10"))


@dataclass(frozen=True)
class FluidSection:
    """[fluid]: grid N; mode "dynamic" (the DNS evolves) or "frozen" (the spun-up field is
    held); spin-up step counts; FFT/numba threads; compute_spinup (run the spin-up if it is not
    cached); u_rms used for Ad. The default step counts (5000 + 3000 averaging steps) are
    those of ``python -m dnsdem spinup``, so the scenes share its cached field."""

    N: int = 128
    mode: str = "dynamic"
    spinup_steps: int = 5000
    average_steps: int = 3000
    threads: int = 2
    compute_spinup: bool = True
    u_rms: float = U_RMS

    def __post_init__(self) -> None:
        _integer("N", self.N, 8)
        if self.N % 2:
            raise ValueError(f"N must be even, got {self.N}")
        choice("mode", self.mode, ("dynamic", "frozen"))
        _integer("spinup_steps", self.spinup_steps, 0)
        _integer("average_steps", self.average_steps, 0)
        _integer("threads", self.threads, 1)
        _bool("compute_spinup", self.compute_spinup)
        positive("u_rms", self.u_rms)


@dataclass(frozen=True)
class NumericsSection:
    """[numerics]: dt_F, dt_p, dt_C [T0]; interpolation kernel; v_max [U0] of the search
    radius; flag_gap_ratio (gap/r_p below which a pair is resolved with dt_C);
    min_contact_steps (stop if t_c/dt_C is lower); stick_time [T0] of the collision log;
    interpolate_every: particle steps between interpolations of u, ω (1 = every step);
    isolated_flight: how a particle with no neighbour in reach crosses the fluid step —
    ``"exact"`` (default: one step, exact for linear drag under the step's frozen fluid
    velocity, docs/dem-models.md; checked against the other at Ad = 1.3, 13 and 64 within the
    seed spread, docs/validation.md; with ``contact = "hit-and-stick"`` free rigid bodies
    too) or ``"substeps"`` (the n_p particle steps of everyone
    else, as the committed reference matrix ran);
    settled_agglomerates: ``"soft"`` (every agglomerate is sub-stepped with its contact laws)
    or ``"rigid"``: an agglomerate that nothing can reach within the fluid step and whose
    members move with its rigid motion to within settle_speed [U0] crosses the step as one
    rigid body, except on every soft_every-th fluid step, when all take up the fluid load of
    the moment with their contact laws (docs/dem-models.md; jkr and elastic contacts, with
    isolated_flight = "exact"; checked against the soft stepping at Ad = 1.3, 13 and 64,
    docs/validation.md); ``"auto"`` (default): ``"rigid"`` where it applies, ``"soft"``
    elsewhere (:attr:`SceneConfig.settled_stepping`)."""

    dt_fluid: float = 0.005
    dt_particle: float = 2.5e-4
    dt_collision: float = 6.25e-6
    kernel: str = "roma3"
    v_max: float = 1.5
    flag_gap_ratio: float = 0.01
    min_contact_steps: float = 20.0
    stick_time: float = 0.01
    interpolate_every: int = 1
    isolated_flight: str = "exact"
    settled_agglomerates: str = "auto"
    settle_speed: float = 1e-3
    soft_every: int = 10

    def __post_init__(self) -> None:
        _integer("interpolate_every", self.interpolate_every, 1)
        choice("isolated_flight", self.isolated_flight, ISOLATED_FLIGHTS)
        choice("settled_agglomerates", self.settled_agglomerates, SETTLED_AGGLOMERATES)
        positive("settle_speed", self.settle_speed)
        _integer("soft_every", self.soft_every, 1)
        for name in ("dt_fluid", "dt_particle", "dt_collision", "v_max", "flag_gap_ratio"):
            positive(name, getattr(self, name))
        positive("min_contact_steps", self.min_contact_steps)
        positive("stick_time", self.stick_time)
        choice("kernel", self.kernel, ("roma3", "peskin4"))


@dataclass(frozen=True)
class SceneConfig:
    """A whole scene (see the module docstring)."""

    scene: SceneSection = field(default_factory=SceneSection)
    physics: PhysicsSection = field(default_factory=PhysicsSection)
    material: MaterialSection = field(default_factory=MaterialSection)
    fluid: FluidSection = field(default_factory=FluidSection)
    numerics: NumericsSection = field(default_factory=NumericsSection)

    #: Bound on the estimated fluid CFL number 4u′dt_F/Δx (max|u| ≈ 4u′ in the forced
    #: turbulence; the paper's scene has 0.11): above it the explicit AB2 step is unstable.
    MAX_CFL = 0.5

    def __post_init__(self) -> None:
        s, num, fl = self.scene, self.numerics, self.fluid
        check_settled_agglomerates(
            num.settled_agglomerates, self.physics.contact, num.isolated_flight
        )
        if s.t_end < num.dt_fluid * (1.0 - 1e-9):
            raise ValueError(
                f"t_end = {s.t_end:g} is below dt_fluid = {num.dt_fluid:g}: the scene would run "
                "no fluid step"
            )
        cfl = 4.0 * fl.u_rms * num.dt_fluid / (2.0 * math.pi / fl.N)
        if cfl > self.MAX_CFL:
            raise ValueError(
                f"dt_fluid = {num.dt_fluid:g} is unstable at N = {fl.N}: the CFL number "
                f"4u'dt_F/dx = {cfl:.3g} exceeds {self.MAX_CFL:g}"
            )
        tau_p = 2.0 * s.density * s.radius**2 / (9.0 * VISCOSITY)
        if self.physics.motion == "inertial" and not num.dt_particle < tau_p:
            raise ValueError(
                f"dt_particle = {num.dt_particle:g} must be below the particle response time "
                f"tau_p = {tau_p:.3g} (explicit drag)"
            )
        for name, a, b in (
            ("dt_fluid/dt_particle", num.dt_fluid, num.dt_particle),
            ("dt_particle/dt_collision", num.dt_particle, num.dt_collision),
        ):
            r = a / b
            if round(r) < 1 or abs(r - round(r)) > 1e-9 * r:
                raise ValueError(f"{name} must be a positive integer, got {r:g}")

    @property
    def settled_stepping(self) -> str:
        """How this scene's settled agglomerates step, ``"soft"`` or ``"rigid"``
        (:func:`settled_stepping` of ``[numerics] settled_agglomerates``)."""
        num = self.numerics
        return settled_stepping(num.settled_agglomerates, self.physics.contact, num.isolated_flight)

    @property
    def n_fluid_steps(self) -> int:
        """Fluid steps of the whole run, round(t_end/dt_fluid)."""
        return round(self.scene.t_end / self.numerics.dt_fluid)

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """Plain nested dict (TOML/JSON-able)."""
        return dataclasses.asdict(self)

    def to_toml(self) -> str:
        """The scene as TOML text (round-trips through :func:`parse_scene`)."""
        lines = []
        for sec, values in self.as_dict().items():
            lines.append(f"[{sec}]")
            for k, v in values.items():
                if isinstance(v, bool):
                    lines.append(f"{k} = {'true' if v else 'false'}")
                elif isinstance(v, str):
                    lines.append(f'{k} = "{v}"')
                else:
                    lines.append(f"{k} = {v!r}")
            lines.append("")
        return "\n".join(lines)


_SECTIONS = {
    "scene": SceneSection,
    "physics": PhysicsSection,
    "material": MaterialSection,
    "fluid": FluidSection,
    "numerics": NumericsSection,
}


def parse_scene(data: dict[str, Any]) -> SceneConfig:
    """A :class:`SceneConfig` from a nested mapping; unknown tables or keys raise ValueError."""
    unknown = sorted(set(data) - set(_SECTIONS))
    if unknown:
        raise ValueError(
            f"unknown scene table(s): {', '.join(unknown)}; valid: {', '.join(_SECTIONS)}"
        )
    parts = {}
    for name, cls in _SECTIONS.items():
        values = data.get(name, {})
        if not isinstance(values, dict):
            raise ValueError(f"[{name}] must be a table")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        bad = sorted(set(values) - set(fields))
        if bad:
            raise ValueError(
                f"unknown key(s) in [{name}]: {', '.join(bad)}; valid: {', '.join(fields)}"
            )
        conv = {}
        for k, v in values.items():
            default = fields[k].default
            if isinstance(default, float) and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            conv[k] = v
        if name == "physics" and conv.get("contact") == "hit-and-stick":
            conv.setdefault("lubrication", False)  # not resolved by this kind (PhysicsSection)
        if name == "physics" and conv.get("motion") == "tracer":
            for k, v in TRACER_PHYSICS.items():
                conv.setdefault(k, v)
        parts[name] = cls(**conv)
    return SceneConfig(**parts)


def load_scene(path: str | Path) -> SceneConfig:
    """Read a scene TOML file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ValueError(f"cannot read scene file {p}: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"scene file {p} is not valid TOML: {exc}") from None
    return parse_scene(data)


_LEAN = {"paper": (128, 1), "lean64": (64, 2), "lean32": (32, 4)}


def preset_names() -> list[str]:
    """Names of all presets: ``<variant>-St<St_k>-Ad<Ad>`` for the paper matrix."""
    return [f"{v}-St{st:g}-Ad{ad:g}" for v in _LEAN for st in PAPER_STOKES for ad in PAPER_ADHESION]


def preset(name: str, **sections: dict[str, Any]) -> SceneConfig:
    """The preset ``name`` (see :func:`preset_names`), with optional per-table overrides,
    e.g. ``preset("lean32-St5.8-Ad64", physics={"contact": "ghost"})``."""
    try:
        variant, st_part, ad_part = name.split("-")
        if not (st_part.startswith("St") and ad_part.startswith("Ad")):
            raise ValueError(name)
        st = float(st_part.removeprefix("St"))
        ad = float(ad_part.removeprefix("Ad"))
        grid, factor = _LEAN[variant]
    except (ValueError, KeyError):
        raise ValueError(f"unknown preset {name!r}; e.g. {preset_names()[16]!r}") from None
    if st not in PAPER_STOKES or ad not in PAPER_ADHESION:
        raise ValueError(
            f"preset {name!r} is not in the paper matrix St_k ∈ {PAPER_STOKES}, "
            f"Ad ∈ {PAPER_ADHESION}"
        )
    st_exact = st
    if factor > 1:  # exact St_k of the paper density at r_p = 0.01, kept by ρ_p ∝ r_p^{-2}
        st_exact = stokes_number(PAPER_STOKES_DENSITIES[st], 0.01, VISCOSITY, TAU_K)
    base = {
        "scene": {
            "name": name,
            "St_k": st_exact,
            "Ad": ad,
            "n_particles": 40_000 // factor**3,
            "radius": 0.01 * factor,
        },
        "fluid": {"N": grid},
    }
    for sec, values in sections.items():
        base.setdefault(sec, {}).update(values)
    return parse_scene(base)


def _integer(name: str, value: object, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ValueError(f"{name} must be an integer >= {lo}, got {value!r}")
    return value


def _bool(name: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return value
