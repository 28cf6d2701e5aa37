"""Pair contact physics in the LAMMPS-GRANULAR manner: normal, damping, sliding, twisting,
rolling and lubrication sub-models (seed Eqs. 6–8, 10; ``dnsdem-models.md`` §3.4, §4).

Each sub-model is a frozen dataclass that validates its own coefficients; :class:`ContactModel`
combines them for monodisperse spheres in the paper's units and packs the coefficients into one
float64 vector (``PRM_*`` indices) for the compiled pair law :func:`pair_interaction`. The JKR
formulas are **not** rewritten here: they are compiled from :mod:`smolagg.jkr`
(``numba.njit(smolagg.jkr.<function>)``), so the DEM and smolagg's head-on integrator share them.

Conventions (pair i < j): n = (x_j − x_i)/|x_j − x_i|, overlap δ = 2r_p − |x_j − x_i| (> 0 in
compression), v_ij = v_i − v_j, approach rate δ̇ = v_ij·n. R = r_p/2, m_ij = m/2.

Contact kinds (``KINDS``):

* ``"jkr"``: JKR normal force P = 4F_C(â³ − â^{3/2}) with hysteresis — contact forms when δ ≥ 0
  first holds (force jumps to −(8/9)F_C) and breaks when δ < −δ_C (seed Eq. 7 text);
  damping η_N = 2α(m_ij a E_ij/3)^{1/2}; sliding, twisting and rolling spring–dashpot–sliders
  with the critical limits of seed Eq. (8) and the Luding/LAMMPS spring reset at the limit.
* ``"hit-and-stick"``: the strong-adhesion limit without contact mechanics. The DEM integrator
  does not call :func:`pair_interaction` for this kind: spheres that touch (δ ≥ 0) bond for
  good and every agglomerate moves as one rigid body (:mod:`dnsdem.dem.rigid`, the rigid
  kernel of :mod:`dnsdem.dem.integrator`; no dt_C, no contact forces, no breaks). Lubrication
  does not act (the approach is not resolved; the integrator rejects it enabled). In
  :func:`pair_interaction` and :func:`simulate_pair` the kind is the JKR bond that never
  breaks and never slips (no slider limits), kept as a two-body reference.
* ``"elastic"``: Hertz, non-adhesive (F_C = 0): P = 4E_ij a³/(3R) with a = (Rδ)^{1/2}, contact
  while δ > 0; the same damping; sliding/twisting limits with F_C = 0 (μ_f P); no rolling.
* ``"ghost"``: no force; a "contact" is an overlap (δ ≥ 0), logged for the collision statistics.

Reduced stiffness (``stiffness_scale`` λ, after Chen, Liu & Li 2019, ``dnsdem-models.md``
§4.10): E → λE with γ → λ^{2/5}γ keeps the collision parameter B (seed Eq. 19) and hence the
head-on outcome. F_C scales as λ^{2/5} and a_0 as λ^{−1/5}; the critical sliding force and
rolling torque (∝ F_C) are restored by λ^{−2/5}, the twisting torque (∝ aF_C) by λ^{−1/5}, so
the limits equal those of the unscaled material.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numba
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
    "TwoBodyResult",
    "pair_interaction",
    "simulate_pair",
]

#: Contact kinds and their integer codes in the compiled code.
KINDS: dict[str, int] = {"jkr": 0, "hit-and-stick": 1, "elastic": 2, "ghost": 3}
KIND_JKR, KIND_STICK, KIND_ELASTIC, KIND_GHOST = 0, 1, 2, 3

# Events returned by pair_interaction.
EVENT_NONE, EVENT_FORMED, EVENT_BROKEN = 0, 1, 2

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

# The JKR laws, compiled from smolagg (not rewritten).
_jkr_sqrt_a_hat = numba.njit(jkr.contact_radius_ratio_sqrt_warm, cache=True)
_jkr_force = numba.njit(jkr.normal_elastic_force, cache=True)
_jkr_damping = numba.njit(jkr.normal_damping_coefficient, cache=True)
_S_TOUCH = math.sqrt(jkr.A_HAT_TOUCH)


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
        """G_ij from 1/G_ij = 2(2 − σ)/G, G = E/(2(1 + σ)) (``dnsdem-models.md`` §4.1)."""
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
    stiffness_factor : k_T = factor·G_ij·a; 8 (Mindlin no-slip; ``dnsdem-models.md`` §4.4)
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
    damping : ``"critical"``: η_R = α R (m_ij k_R/R)^{1/2} (``dnsdem-models.md`` §4.6, [R]);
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
    with h clamped to h ≥ h_min (``dnsdem-models.md`` §3.4).

    Parameters
    ----------
    enabled : switch; viscosity : μ [M0/(L0 T0)] (paper 1e-3);
    cutoff_ratio : h_cut/r_p (seed 0.01); minimum_ratio : h_min/r_p (seed 2e-4)
    in_contact : also act while the pair is in contact, with h = h_min (the reading of
        ``dnsdem-models.md`` §3.4, [S/U]). Default False: the force acts on the approach and
        after a break, not during contact. With True, the damping 6πμR²/h_min (0.24 in paper
        units, a third of critical for the JKR contact) captures even weakly adhesive
        collisions: at Ad = 1.3, St_k = 5.8 a head-on impact at v_cn = 0.3 (B = 0.059) sticks,
        whereas the seed paper reports nearly non-adhesive behaviour at Ad = 1.3.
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
        return 4.0 / 3.0 * math.pi * self.density * self.radius**3

    @property
    def moment_of_inertia(self) -> float:
        """I = (2/5) m r_p²."""
        return 0.4 * self.mass * self.radius**2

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
        return (
            2.87
            * (self.reduced_mass**2 / (self.reduced_radius * self.effective_modulus**2 * v)) ** 0.2
        )

    def pack(self) -> np.ndarray:
        """The coefficient vector of :func:`pair_interaction` (indices ``PRM_*``)."""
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


# --------------------------------------------------------------------------------------------
# Compiled pair law
@numba.extending.register_jitable
def _tangent_rotate(h, k, c, nx, ny, nz):
    # Rotate the spring h[k, c:c+3] into the plane ⟂ n, keeping its magnitude.
    sx, sy, sz = h[k, c], h[k, c + 1], h[k, c + 2]
    mag = math.sqrt(sx * sx + sy * sy + sz * sz)
    if mag == 0.0:
        return
    dn = sx * nx + sy * ny + sz * nz
    tx, ty, tz = sx - dn * nx, sy - dn * ny, sz - dn * nz
    tm = math.sqrt(tx * tx + ty * ty + tz * tz)
    if tm == 0.0:
        h[k, c], h[k, c + 1], h[k, c + 2] = 0.0, 0.0, 0.0
        return
    f = mag / tm
    h[k, c], h[k, c + 1], h[k, c + 2] = tx * f, ty * f, tz * f


@numba.extending.register_jitable
def pair_interaction(kind, lub, p, i, j, dx, dy, dz, v, w, contact, hist, k, dt, t, force, torque):
    """Forces and torques of pair k = (i, j) for one step; updates its history.

    Compiled pair law (``register_jitable``; called from the integrator's kernels). ``kind``
    (a ``KINDS`` code) and ``lub`` (bool) are compile-time constants in the specialised kernels.

    Parameters
    ----------
    p : packed coefficients (:meth:`ContactModel.pack`); i, j : particle indices (i < j);
    dx, dy, dz : minimum-image x_j − x_i [L0]; v, w : velocities and angular velocities (n, 3);
    contact : int8 (m,) contact flags; hist : (m, HIST_SIZE) histories (``state.H_*``);
    k : row of the pair; dt : step [T0]; t : time at the start of the step [T0];
    force, torque : (n, 3) accumulators (added to).

    Returns
    -------
    int : ``EVENT_NONE``, ``EVENT_FORMED`` (the contact formed in this step; v_cn is stored
    in hist[k, 9] and the start time in hist[k, 8]) or ``EVENT_BROKEN``.
    """
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if r > 0.0:
        nx, ny, nz = dx / r, dy / r, dz / r
    else:  # coincident centres (ghosts passing through each other): any direction
        nx, ny, nz = 1.0, 0.0, 0.0
    rp = p[PRM_RADIUS]
    delta = 2.0 * rp - r
    vx = v[i, 0] - v[j, 0]
    vy = v[i, 1] - v[j, 1]
    vz = v[i, 2] - v[j, 2]
    ddot = vx * nx + vy * ny + vz * nz
    event = 0
    in_c = contact[k] != 0
    # --- state machine -----------------------------------------------------------------------
    if not in_c:
        if delta >= 0.0:
            in_c = True
            contact[k] = 1
            for c in range(8):
                hist[k, c] = 0.0
            hist[k, 7] = _S_TOUCH
            hist[k, 8] = t
            hist[k, 9] = ddot
            event = 1
    else:
        if kind == KIND_JKR:
            if delta < -p[PRM_DC]:
                in_c = False
        elif kind == KIND_ELASTIC or kind == KIND_GHOST:
            if delta < 0.0:
                in_c = False
        if not in_c:
            contact[k] = 0
            event = 2
    fnx, fny, fnz = 0.0, 0.0, 0.0
    # --- lubrication (seed Eq. 10), on i: −(6πμR²/h) δ̇ n --------------------------------------
    if lub and kind != KIND_GHOST:
        gap = -delta
        if (in_c and p[PRM_LUB_IN_CONTACT] > 0.0) or (not in_c and gap < p[PRM_H_CUT]):
            h = p[PRM_H_MIN] if in_c else max(gap, p[PRM_H_MIN])
            rr = p[PRM_R]
            fl = -6.0 * math.pi * p[PRM_LUB_MU] * rr * rr / h * ddot
            fnx += fl * nx
            fny += fl * ny
            fnz += fl * nz
    if in_c and kind != KIND_GHOST:
        rr = p[PRM_R]
        fc = p[PRM_FC]
        # --- normal elastic + damping ------------------------------------------------------------
        if kind == KIND_ELASTIC:
            a = math.sqrt(rr * max(delta, 0.0))
            pn = 4.0 * p[PRM_EIJ] * a * a * a / (3.0 * rr)
            a_hat = 0.0
        else:
            x = delta / p[PRM_DC]
            if x < -1.0:
                x = -1.0  # hit-and-stick: the bond holds at the end of the stable branch
            s = _jkr_sqrt_a_hat(x, hist[k, 7])
            hist[k, 7] = s
            a_hat = s * s
            a = a_hat * p[PRM_A0]
            pn = _jkr_force(a_hat, fc)
        eta_n = _jkr_damping(p[PRM_ALPHA], p[PRM_MIJ], a, p[PRM_EIJ])
        fn = pn + eta_n * ddot
        fnx -= fn * nx
        fny -= fn * ny
        fnz -= fn * nz
        # --- sliding (seed Eqs. 6b, 8a) -----------------------------------------------------------
        sticky = kind == KIND_STICK
        f_crit = p[PRM_MU] * abs(pn + 2.0 * fc) * p[PRM_LIMIT_F]
        kt = p[PRM_KT_FACTOR] * p[PRM_GIJ] * a
        eta_t = p[PRM_ETA_T_RATIO] * eta_n
        wsx = rp * (w[i, 0] + w[j, 0])
        wsy = rp * (w[i, 1] + w[j, 1])
        wsz = rp * (w[i, 2] + w[j, 2])
        vsx = vx - ddot * nx + (wsy * nz - wsz * ny)
        vsy = vy - ddot * ny + (wsz * nx - wsx * nz)
        vsz = vz - ddot * nz + (wsx * ny - wsy * nx)
        _tangent_rotate(hist, k, 0, nx, ny, nz)
        hist[k, 0] += vsx * dt
        hist[k, 1] += vsy * dt
        hist[k, 2] += vsz * dt
        ftx = -kt * hist[k, 0] - eta_t * vsx
        fty = -kt * hist[k, 1] - eta_t * vsy
        ftz = -kt * hist[k, 2] - eta_t * vsz
        ft = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
        if not sticky and ft > f_crit:
            if ft > 0.0:
                sc = f_crit / ft
                ftx, fty, ftz = ftx * sc, fty * sc, ftz * sc
            if kt > 0.0:
                hist[k, 0] = -(ftx + eta_t * vsx) / kt
                hist[k, 1] = -(fty + eta_t * vsy) / kt
                hist[k, 2] = -(ftz + eta_t * vsz) / kt
        fnx += ftx
        fny += fty
        fnz += ftz
        # τ_i = τ_j = r_p n × F_t
        tqx = rp * (ny * ftz - nz * fty)
        tqy = rp * (nz * ftx - nx * ftz)
        tqz = rp * (nx * fty - ny * ftx)
        torque[i, 0] += tqx
        torque[i, 1] += tqy
        torque[i, 2] += tqz
        torque[j, 0] += tqx
        torque[j, 1] += tqy
        torque[j, 2] += tqz
        # --- twisting (seed Eqs. 6c, 8b) ----------------------------------------------------------
        om_t = (w[i, 0] - w[j, 0]) * nx + (w[i, 1] - w[j, 1]) * ny + (w[i, 2] - w[j, 2]) * nz
        hist[k, 3] += om_t * dt
        k_tw = 0.5 * kt * a * a
        eta_tw = 0.5 * eta_t * a * a
        mt = -k_tw * hist[k, 3] - eta_tw * om_t
        m_crit = p[PRM_TWIST_ARM] * a * f_crit * p[PRM_LIMIT_T] / p[PRM_LIMIT_F]
        if not sticky and abs(mt) > m_crit:
            mt = m_crit if mt > 0.0 else -m_crit
            if k_tw > 0.0:
                hist[k, 3] = -(mt + eta_tw * om_t) / k_tw
        torque[i, 0] += mt * nx
        torque[i, 1] += mt * ny
        torque[i, 2] += mt * nz
        torque[j, 0] -= mt * nx
        torque[j, 1] -= mt * ny
        torque[j, 2] -= mt * nz
        # --- rolling (seed Eqs. 6d, 8c) -----------------------------------------------------------
        if fc > 0.0:
            kr = 4.0 * fc * a_hat * math.sqrt(a_hat)
            mr_crit = kr * p[PRM_THETA] * rr * p[PRM_LIMIT_F]
            eta_r = 0.0
            if p[PRM_ROLL_DAMP] > 0.0:
                eta_r = p[PRM_ALPHA] * rr * math.sqrt(p[PRM_MIJ] * kr / rr)
            drx = w[i, 0] - w[j, 0]
            dry = w[i, 1] - w[j, 1]
            drz = w[i, 2] - w[j, 2]
            vlx = -rr * (dry * nz - drz * ny)
            vly = -rr * (drz * nx - drx * nz)
            vlz = -rr * (drx * ny - dry * nx)
            _tangent_rotate(hist, k, 4, nx, ny, nz)
            hist[k, 4] += vlx * dt
            hist[k, 5] += vly * dt
            hist[k, 6] += vlz * dt
            qx = kr * hist[k, 4] + eta_r * vlx
            qy = kr * hist[k, 5] + eta_r * vly
            qz = kr * hist[k, 6] + eta_r * vlz
            qm = math.sqrt(qx * qx + qy * qy + qz * qz)
            if not sticky and qm > mr_crit:
                sc = mr_crit / qm
                qx, qy, qz = qx * sc, qy * sc, qz * sc
                hist[k, 4] = (qx - eta_r * vlx) / kr
                hist[k, 5] = (qy - eta_r * vly) / kr
                hist[k, 6] = (qz - eta_r * vlz) / kr
            # τ_i = n × Q, τ_j = −τ_i
            tx = ny * qz - nz * qy
            ty = nz * qx - nx * qz
            tz = nx * qy - ny * qx
            torque[i, 0] += tx
            torque[i, 1] += ty
            torque[i, 2] += tz
            torque[j, 0] -= tx
            torque[j, 1] -= ty
            torque[j, 2] -= tz
    force[i, 0] += fnx
    force[i, 1] += fny
    force[i, 2] += fnz
    force[j, 0] -= fnx
    force[j, 1] -= fny
    force[j, 2] -= fnz
    return event


# --------------------------------------------------------------------------------------------
# Two bodies without fluid (the analytic twins of the tests)
@functools.cache
def _two_body_kernel():
    # compiled on first use, with the dependency key of the integrator's kernels (see
    # dnsdem.dem.integrator.dependency_key): pair_interaction and smolagg.jkr are inlined
    from dnsdem.dem.integrator import KERNEL_DEPENDENCIES, dependency_key

    dep_key = dependency_key(*KERNEL_DEPENDENCIES)

    @numba.njit(cache=True)
    def kernel(kind, lub, p, x, v, w, mass, inertia, dt, n_steps, stop_after_break):
        if dep_key < 0:
            return 0, 0, math.nan, math.nan, math.nan, 0, np.int8(0)
        return _two_body(kind, lub, p, x, v, w, mass, inertia, dt, n_steps, stop_after_break)

    return kernel


@numba.extending.register_jitable
def _two_body(kind, lub, p, x, v, w, mass, inertia, dt, n_steps, stop_after_break):
    # Symplectic Euler on two particles: (v, Ω) from the forces at step start, then x.
    contact = np.zeros(1, np.int8)
    hist = np.zeros((1, 11))
    force = np.zeros((2, 3))
    torque = np.zeros((2, 3))
    n_formed = 0
    n_broken = 0
    v_cn = math.nan
    t_form = math.nan
    t_break = math.nan
    steps = 0
    for s in range(n_steps):
        force[:, :] = 0.0
        torque[:, :] = 0.0
        t = s * dt
        ev = pair_interaction(
            kind,
            lub,
            p,
            0,
            1,
            x[1, 0] - x[0, 0],
            x[1, 1] - x[0, 1],
            x[1, 2] - x[0, 2],
            v,
            w,
            contact,
            hist,
            0,
            dt,
            t,
            force,
            torque,
        )
        if ev == 1:
            n_formed += 1
            if n_formed == 1:
                v_cn = hist[0, 9]
                t_form = t
        elif ev == 2:
            n_broken += 1
            t_break = t
        for q in range(2):
            for c in range(3):
                v[q, c] += dt * force[q, c] / mass
                w[q, c] += dt * torque[q, c] / inertia
                x[q, c] += dt * v[q, c]
        steps = s + 1
        if stop_after_break and n_broken > 0:
            break
    return n_formed, n_broken, v_cn, t_form, t_break, steps, contact[0]


@dataclass(frozen=True)
class TwoBodyResult:
    """End state of :func:`simulate_pair` (paper units).

    Attributes
    ----------
    position, velocity, angular_velocity : (2, 3) at the end
    in_contact : contact flag at the end; n_formed, n_broken : contact events
    impact_velocity : δ̇ at the first contact formation [U0]; t_formed, t_broken [T0]
    n_steps : steps taken
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    in_contact: bool
    n_formed: int
    n_broken: int
    impact_velocity: float
    t_formed: float
    t_broken: float
    n_steps: int


def simulate_pair(
    model: ContactModel,
    position: np.ndarray,
    velocity: np.ndarray,
    angular_velocity: np.ndarray | None = None,
    *,
    dt: float,
    n_steps: int,
    stop_after_break: bool = True,
) -> TwoBodyResult:
    """Integrate two particles interacting only through ``model`` (no fluid, no box).

    Symplectic Euler with step ``dt`` [T0] for at most ``n_steps`` steps; stops after the first
    contact break if ``stop_after_break``. Arrays are (2, 3) and are not modified.
    """
    dt = positive("dt", dt)
    x = np.array(position, dtype=np.float64, copy=True)
    v = np.array(velocity, dtype=np.float64, copy=True)
    w = np.zeros((2, 3)) if angular_velocity is None else np.array(angular_velocity, float)
    if x.shape != (2, 3) or v.shape != (2, 3) or w.shape != (2, 3):
        raise ValueError("position, velocity and angular_velocity must have shape (2, 3)")
    r = _two_body_kernel()(
        model.kind_code,
        model.lubrication.enabled,
        model.pack(),
        x,
        v,
        w,
        model.mass,
        model.moment_of_inertia,
        dt,
        int(n_steps),
        bool(stop_after_break),
    )
    return TwoBodyResult(x, v, w, bool(r[6]), int(r[0]), int(r[1]), r[2], r[3], r[4], int(r[5]))
