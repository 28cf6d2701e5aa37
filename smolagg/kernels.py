"""Collision kernels Γ(i, j) [m³/s] between agglomerates of i and j primaries.

One small interface: a :class:`Kernel` is called on arrays of sizes, ``kernel(i, j)``, and
builds the symmetric matrix for sizes 1..N with ``kernel.matrix(N)`` (index 0 ↔ size 1).
``kernel.with_sticking(Θ)`` gives the agglomeration kernel Γ_a = ΘΓ (seed Eq. 12).

Kernels: the analytic test kernels (constant, additive, product), Saffman–Turner, Abrahamson
(large-inertia limit) and the Zhou–Wexler–Wang bidisperse kernel Γ = 2πR²⟨|w_r|⟩g12 (seed
Eq. 15) with gyration-radius collision spheres R = R_g(i) + R_g(j) and each agglomerate's own
Stokes number. The formulas are written out in ``docs/kernels.md`` (equation tags (K0),
(K1), (W1)–(W3), (G1)–(G3) refer to it); the choices the sources leave open are options of
:class:`ZWWOptions`:

* ``accel_factor`` F_A of the accelerative term (W3): default **1** (``docs/kernels.md``:
  (W3) with F_A = 1 already is the radial one-component variance); 1/3 is libcloudph++'s
  coding, 3 a possible reading of ZWW's print.
* ``g11_model``: ``"onishi"`` (default, (G2), Re_λ-dependent), ``"reade-collins"`` ((G3),
  R/η-dependent), ``"reade-collins-relambda"`` ((G3) with (g − 1) scaled by Re_λ/54, a
  reconstruction of WWZ's linear-Re_λ statement), ``"none"`` (g = 1), or
  ``"tabulated"`` (measured g11(St), e.g. from dnsdem).
* ``g12_mode``: ``"normalised"`` (default; ρ12(ψ)/ρ12(1), so g12 = g11 for identical pairs
  and the kernel matrix is continuous across its diagonal) or ``"raw"`` ((G1) as printed).
* ``gamma_times_psi``: multiply the KK time-scale ratio γ by ψ (default True, as the only
  code source does).
* ``velocity_table``: measured monomer ⟨|w_r|⟩/⟨|w_r|⟩₀ against St (tabulated calibration).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from smolagg._checks import choice, in_closed_interval, non_negative
from smolagg.fractal import AgglomerateModel, real_sizes
from smolagg.params import Scene, Turbulence

SQRT_2_OVER_PI = math.sqrt(2.0 / math.pi)


# ============================================================================================
# Pure formulas (vectorised; arguments in SI)
# ============================================================================================
def saffman_turner(collision_radius, dissipation_rate: float, kinematic_viscosity: float):
    """Γ0 = (8πε/(15ν))^{1/2} R³ [m³/s] (Saffman & Turner 1956; docs/kernels.md (K0)).

    collision_radius R [m], dissipation_rate ε [m²/s³], kinematic_viscosity ν [m²/s].
    """
    r = np.asarray(collision_radius, dtype=float)
    return math.sqrt(8.0 * math.pi * dissipation_rate / (15.0 * kinematic_viscosity)) * r**3


def shear_variance(collision_radius, dissipation_rate: float, kinematic_viscosity: float):
    """⟨w_r²⟩_S = R²ε/(15ν) [m²/s²], the shear (Saffman–Turner) radial variance.
    ``docs/kernels.md`` (W2)."""
    r = np.asarray(collision_radius, dtype=float)
    return r**2 * dissipation_rate / (15.0 * kinematic_viscosity)


def inertia_ratio(tau_1, tau_2):
    """ψ = max(τ1/τ2, τ2/τ1) ≥ 1 [-] (also ZWW's α in ρ12)."""
    t1 = np.asarray(tau_1, dtype=float)
    t2 = np.asarray(tau_2, dtype=float)
    return np.maximum(t1 / t2, t2 / t1)


def accelerative_variance(
    tau_1,
    tau_2,
    u_rms: float,
    eddy_time: float,
    kolmogorov_velocity: float,
    accel_factor: float = 1.0,
    gamma_times_psi: bool = True,
):
    """⟨w_r²⟩_A [m²/s²], the Kruis–Kusters accelerative term as modified by ZWW.
    ``docs/kernels.md`` (W3).

    ⟨w_r²⟩_A = F_A C_w u′² γ/(γ − 1) B1 B2, with θ_i = 2.5τ_i/T_e,
    B1 = (θ1 + θ2) − [4θ1θ2/(θ1 + θ2)] ((1 + θ1 + θ2)/((1 + θ1)(1 + θ2)))^{1/2},
    B2 = 1/((1 + θ1)(1 + θ2)) − 1/((1 + γθ1)(1 + γθ2)),
    C_w = 1 + 0.6 exp[−(ψ − 1)^{1.5}], γ = 0.183 u′²/v_k² (× ψ).

    Parameters
    ----------
    tau_1, tau_2 : response times τ_i [s]
    u_rms : u′ [m/s], rms of one component
    eddy_time : T_e [s]
    kolmogorov_velocity : v_k [m/s]
    accel_factor : F_A [-]
    gamma_times_psi : multiply γ by ψ
    """
    t1 = np.asarray(tau_1, dtype=float)
    t2 = np.asarray(tau_2, dtype=float)
    th1 = 2.5 * t1 / eddy_time
    th2 = 2.5 * t2 / eddy_time
    gamma0 = kk_time_scale_ratio(u_rms, kolmogorov_velocity)
    return accelerative_core(th1, th2, gamma0, gamma_times_psi, accel_factor * u_rms**2)


def kk_time_scale_ratio(u_rms: float, kolmogorov_velocity: float) -> float:
    """γ0 = 0.183 u′²/v_k² [-], the Kruis–Kusters Lagrangian time-scale ratio (docs/kernels.md W3);
    the model needs γ0 > 1 (Re_λ > ~21)."""
    gamma0 = 0.183 * u_rms**2 / kolmogorov_velocity**2
    if gamma0 <= 1.0:
        raise ValueError(
            "the ZWW accelerative term needs γ = 0.183 u'^2/v_k^2 > 1, i.e. Re_lambda > ~21; "
            f"got γ = {gamma0:.3g}"
        )
    return gamma0


def accelerative_core(theta_1, theta_2, gamma_0, gamma_times_psi, scale):
    """Array-or-scalar core of (W3) in θ_i = 2.5τ_i/T_e, γ0 = 0.183u′²/v_k², scale = F_A u′².

    Only arithmetic, ``np.sqrt``, ``np.exp`` and ``np.maximum``, so numpy evaluates it on arrays
    and numba compiles it for scalars (``smolagg._kernels_numba``).
    """
    psi = np.maximum(theta_1 / theta_2, theta_2 / theta_1)
    gamma = gamma_0 * psi if gamma_times_psi else gamma_0 + 0.0 * psi
    s = theta_1 + theta_2
    prod = (1.0 + theta_1) * (1.0 + theta_2)
    b1 = s - 4.0 * theta_1 * theta_2 / s * np.sqrt((1.0 + s) / prod)
    b2 = 1.0 / prod - 1.0 / ((1.0 + gamma * theta_1) * (1.0 + gamma * theta_2))
    x = psi - 1.0
    cw = 1.0 + 0.6 * np.exp(-x * np.sqrt(x))
    return scale * cw * (gamma / (gamma - 1.0)) * b1 * b2


def mean_radial_velocity(shear_var, accel_var):
    """⟨|w_r|⟩ = (2/π)^{1/2} (⟨w_r²⟩_S + ⟨w_r²⟩_A)^{1/2} [m/s], Gaussian closure.
    ``docs/kernels.md`` (W1)."""
    return SQRT_2_OVER_PI * np.sqrt(np.asarray(shear_var) + np.asarray(accel_var))


def rdf_onishi(stokes, re_lambda: float):
    """Monodisperse RDF at contact g11(St, Re_λ) [-], the Onishi fit (docs/kernels.md G2).

    A1 = 110, A2 = 0.38, A3 = 0.16, a = max(log2(0.26 Re_λ^{1/2}), 1e-20),
    C_A = 0.06 Re_λ^{0.3}, C_B = 0.4, St_A = (A2 Re_λ/A1)^{1/4}, St_B = (A2/A3)^{2/3} Re_λ^{1/3};
    g11 = 1 + y1 z_A^a + y2 (1 − z_A)^a + y3 z_B.
    """
    st = np.asarray(stokes, dtype=float)
    a1, a2, a3 = 110.0, 0.38, 0.16
    a = max(math.log2(0.26 * math.sqrt(re_lambda)), 1e-20)
    c_a = 0.06 * re_lambda**0.30
    c_b = 0.4
    st_a = (a2 * re_lambda / a1) ** 0.25
    st_b = (a2 / a3) ** (2.0 / 3.0) * re_lambda ** (1.0 / 3.0)
    low = st <= st_a
    y1 = np.where(low, a1 * st**2, 0.0)
    y2 = np.where(low, 0.0, a2 * re_lambda / np.where(low, 1.0, st) ** 2)
    y3 = a3 * np.sqrt(re_lambda / st)
    z_a = 0.5 * (1.0 - np.tanh((np.log10(st) - math.log10(st_a)) / c_a))
    z_b = 0.5 * (1.0 + np.tanh((np.log10(st) - math.log10(st_b)) / c_b))
    return 1.0 + y1 * z_a**a + y2 * (1.0 - z_a) ** a + y3 * z_b


def rdf_reade_collins(stokes, separation_over_eta):
    """RDF g(r; St) [-] of the Reade & Collins (2000)-type fit at r/η (docs/kernels.md G3).

    g = 1 + c0 (r/η)^{−c1} exp(−0.25 r/η), c0 = 7.92 St^{1.8}/(0.58 + St^{3.29}),
    c1 = 0.61 St^{0.88}/(0.33 + St^{2.38}).
    """
    st = np.asarray(stokes, dtype=float)
    x = np.asarray(separation_over_eta, dtype=float)
    c0 = 7.92 * st**1.80 / (0.58 + st**3.29)
    c1 = 0.61 * st**0.88 / (0.33 + st**2.38)
    return 1.0 + c0 * x ** (-c1) * np.exp(-0.25 * x)


def rho12(psi):
    """ZWW cross-correlation ρ12(ψ) = 2.6e^{−ψ} + 0.205e^{−0.0206ψ}·½[1 + tanh(ψ − 3)].
    ``docs/kernels.md`` (G1)."""
    return rho12_core(np.asarray(psi, dtype=float))


def rho12_core(psi):
    """Array-or-scalar core of :func:`rho12` (numba-compilable)."""
    return 2.6 * np.exp(-psi) + 0.205 * np.exp(-0.0206 * psi) * 0.5 * (1.0 + np.tanh(psi - 3.0))


RHO12_AT_ONE = float(rho12(1.0))


def rdf_bidisperse(g11, g22, psi, mode: str = "normalised"):
    """g12 = 1 + ρ12(ψ)·((g11 − 1)(g22 − 1))^{1/2} [-], (g − 1) clamped ≥ 0.
    ZWW 2001; ``docs/kernels.md`` (G1).

    ``mode="normalised"`` uses ρ12(ψ)/ρ12(1), so identical pairs give g12 = g11; ``"raw"``
    uses (G1) as printed.
    """
    choice("g12_mode", mode, ("normalised", "raw"))
    r = rho12(psi)
    if mode == "normalised":
        r = r / RHO12_AT_ONE
    d = np.sqrt(np.maximum(np.asarray(g11) - 1.0, 0.0) * np.maximum(np.asarray(g22) - 1.0, 0.0))
    return 1.0 + r * d


def zww_kernel_from_parts(collision_radius, mean_rel_velocity, rdf):
    """Γ = 2πR²⟨|w_r|⟩g12(R) [m³/s]. Seed Eq. (15); docs/kernels.md (K1)."""
    r = np.asarray(collision_radius, dtype=float)
    return 2.0 * math.pi * r**2 * np.asarray(mean_rel_velocity) * np.asarray(rdf)


# ============================================================================================
# Kernel interface
# ============================================================================================
class Kernel(ABC):
    """A collision kernel Γ(i, j) [m³/s] on agglomerate sizes (≥ 1; non-integer allowed)."""

    name: str = "kernel"

    def __call__(self, i, j) -> np.ndarray:
        a = real_sizes("i", i)
        b = real_sizes("j", j)
        a, b = np.broadcast_arrays(a, b)
        return self._evaluate(a, b)

    @abstractmethod
    def _evaluate(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Γ on broadcast float arrays of sizes."""

    def matrix(self, n: int) -> np.ndarray:
        """The symmetric (n, n) matrix Γ(i, j) for sizes 1..n (index 0 ↔ size 1) [m³/s]."""
        if int(n) != n or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        n = int(n)
        iu, ju = np.triu_indices(n)
        m = np.empty((n, n))
        vals = self._evaluate(iu + 1.0, ju + 1.0)
        m[iu, ju] = vals
        m[ju, iu] = vals
        return m

    def with_sticking(self, theta: float) -> StickingKernel:
        """Γ_a = ΘΓ, Θ ∈ [0, 1]. Seed Eq. (12)."""
        return StickingKernel(self, theta)

    def describe(self) -> dict[str, Any]:
        """Model name and options, for metadata and reports."""
        return {"kernel": self.name}


@dataclass(frozen=True)
class StickingKernel(Kernel):
    """Agglomeration kernel Γ_a(i, j) = Θ Γ(i, j), Θ ∈ [0, 1] [-]. Seed Eq. (12)."""

    base: Kernel
    theta: float
    name: str = field(default="sticking", init=False)

    def __post_init__(self) -> None:
        in_closed_interval("theta", self.theta, 0.0, 1.0)

    def _evaluate(self, i, j):
        return self.theta * self.base._evaluate(i, j)

    def describe(self) -> dict[str, Any]:
        return {**self.base.describe(), "theta": self.theta}


@dataclass(frozen=True)
class ConstantKernel(Kernel):
    """Γ = K [m³/s] (analytic test kernel)."""

    value: float
    name: str = field(default="constant", init=False)

    def __post_init__(self) -> None:
        non_negative("value", self.value, "m^3/s")

    def _evaluate(self, i, j):
        return np.full(np.broadcast(i, j).shape, self.value)

    def describe(self):
        return {"kernel": self.name, "value": self.value}


@dataclass(frozen=True)
class AdditiveKernel(Kernel):
    """Γ = b (i + j) [m³/s] (analytic test kernel)."""

    coefficient: float
    name: str = field(default="additive", init=False)

    def __post_init__(self) -> None:
        non_negative("coefficient", self.coefficient, "m^3/s")

    def _evaluate(self, i, j):
        return self.coefficient * (i + j)

    def describe(self):
        return {"kernel": self.name, "coefficient": self.coefficient}


@dataclass(frozen=True)
class ProductKernel(Kernel):
    """Γ = b i j [m³/s] (analytic test kernel; gels at b n0 t = 1)."""

    coefficient: float
    name: str = field(default="product", init=False)

    def __post_init__(self) -> None:
        non_negative("coefficient", self.coefficient, "m^3/s")

    def _evaluate(self, i, j):
        return self.coefficient * i * j

    def describe(self):
        return {"kernel": self.name, "coefficient": self.coefficient}


def _structure_meta(s: AgglomerateModel) -> dict[str, Any]:
    return {
        "primary_radius": s.primary_radius,
        "particle_density": s.particle_density,
        "dynamic_viscosity": s.dynamic_viscosity,
        "chi": s.chi,
        "fractal_dimension": s.fractal_dimension,
        "response_time_model": s.response_time_model,
    }


def _turbulence_meta(t: Turbulence) -> dict[str, Any]:
    return {
        "dissipation_rate": t.dissipation_rate,
        "kinematic_viscosity": t.kinematic_viscosity,
        "u_rms": t.u_rms,
        "eddy_turnover_time": t.eddy_turnover_time,
        "re_lambda": t.re_lambda,
    }


def _structure_for_scene(scene: Scene, chi: float, fractal_dimension: float, response_time_model):
    return AgglomerateModel(
        primary_radius=scene.particles.radius,
        particle_density=scene.particles.density,
        dynamic_viscosity=scene.fluid.dynamic_viscosity,
        chi=chi,
        fractal_dimension=fractal_dimension,
        response_time_model=response_time_model,
    )


@dataclass(frozen=True)
class SaffmanTurnerKernel(Kernel):
    """Γ = (8πε/(15ν))^{1/2} (R_g(i) + R_g(j))³ [m³/s]: zero inertia, gyration-radius spheres."""

    turbulence: Turbulence
    structure: AgglomerateModel
    name: str = field(default="saffman-turner", init=False)

    @classmethod
    def for_scene(
        cls, scene: Scene, chi: float = 1.64, fractal_dimension: float = 1.64
    ) -> SaffmanTurnerKernel:
        return cls(scene.turbulence, _structure_for_scene(scene, chi, fractal_dimension, "primary"))

    def _evaluate(self, i, j):
        r = self.structure.radius(i) + self.structure.radius(j)
        t = self.turbulence
        return saffman_turner(r, t.dissipation_rate, t.kinematic_viscosity)

    def describe(self):
        return {
            "kernel": self.name,
            **_turbulence_meta(self.turbulence),
            **_structure_meta(self.structure),
        }


@dataclass(frozen=True)
class AbrahamsonKernel(Kernel):
    """Large-inertia limit (Abrahamson 1975): uncorrelated particle velocities,
    Γ = 2πR²(2/π)^{1/2}(⟨v1′²⟩ + ⟨v2′²⟩)^{1/2} with ⟨v′²⟩ = u′²/(1 + τ/T_L), T_L = T_e [m³/s]."""

    turbulence: Turbulence
    structure: AgglomerateModel
    name: str = field(default="abrahamson", init=False)

    @classmethod
    def for_scene(
        cls,
        scene: Scene,
        chi: float = 1.64,
        fractal_dimension: float = 1.64,
        response_time_model: str = "mass-gyration",
    ) -> AbrahamsonKernel:
        st = _structure_for_scene(scene, chi, fractal_dimension, response_time_model)
        return cls(scene.turbulence, st)

    def _evaluate(self, i, j):
        t = self.turbulence
        r = self.structure.radius(i) + self.structure.radius(j)
        v1 = t.u_rms**2 / (1.0 + self.structure.response_time(i) / t.eddy_turnover_time)
        v2 = t.u_rms**2 / (1.0 + self.structure.response_time(j) / t.eddy_turnover_time)
        return zww_kernel_from_parts(r, SQRT_2_OVER_PI * np.sqrt(v1 + v2), 1.0)

    def describe(self):
        return {
            "kernel": self.name,
            **_turbulence_meta(self.turbulence),
            **_structure_meta(self.structure),
        }


# --------------------------------------------------------------------------------------------
G11_MODELS = ("onishi", "reade-collins", "reade-collins-relambda", "none", "tabulated")


@dataclass(frozen=True)
class ZWWOptions:
    """Choices of the ZWW kernel that the sources leave open (see the module docstring).

    Parameters
    ----------
    accel_factor : F_A [-], default 1
    g11_model : one of ``G11_MODELS``, default ``"onishi"``
    g12_mode : ``"normalised"`` (default) or ``"raw"``
    gamma_times_psi : default True
    g11_table : ((St, ...), (g11, ...)) measured monodisperse RDF at contact, for
        ``g11_model="tabulated"``; interpolated linearly in log St, constant outside
    velocity_table : ((St, ...), (ratio, ...)) measured monomer ⟨|w_r|⟩/⟨|w_r|⟩₀ at contact
        (⟨|w_r|⟩₀ = (2/π)^{1/2} R (ε/15ν)^{1/2}, R = 2r_p). When given, a pair's model
        ⟨|w_r|⟩ is multiplied by c(St̄) = table(St̄)/model_monomer(St̄) at St̄ = (St_i St_j)^{1/2},
        which keeps the model's bidisperse structure and matches the measured monomer values.
    collision_radius_factor : k [-], default 1 (the paper): an agglomerate (A ≥ 2) enters the
        collision radius R = R_c(i) + R_c(j) with R_c = k R_g(A) instead of R_g(A) (Eq. 13);
        its response time keeps R_g. Fractal agglomerates reach further than their gyration
        sphere (the outer radius of a fractal is ((D_f + 2)/D_f)^{1/2} R_g); the DNS-DEM
        calibration (``docs/validation.md``) fits k to the measured Γ(i, j).
    kernel_scale : c [-] in [0.01, 10], default 1: Γ multiplied by c for every pair, the
        monomer-level calibration of g11⟨|w_r|⟩ against a measured Γ(1, 1). It also carries
        what the ZWW model leaves out, such as the lubrication film that keeps weakly inertial
        particles apart (c ≈ 0.03 at St_k = 0.72, ``docs/validation.md``).
    """

    accel_factor: float = 1.0
    g11_model: str = "onishi"
    g12_mode: str = "normalised"
    gamma_times_psi: bool = True
    g11_table: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    velocity_table: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    collision_radius_factor: float = 1.0
    kernel_scale: float = 1.0

    def __post_init__(self) -> None:
        non_negative("accel_factor", self.accel_factor)
        in_closed_interval("collision_radius_factor", self.collision_radius_factor, 0.5, 3.0)
        in_closed_interval("kernel_scale", self.kernel_scale, 0.01, 10.0)
        choice("g11_model", self.g11_model, G11_MODELS)
        choice("g12_mode", self.g12_mode, ("normalised", "raw"))
        if self.g11_model == "tabulated" and self.g11_table is None:
            raise ValueError("g11_table must be given when g11_model='tabulated'")
        for name in ("g11_table", "velocity_table"):
            tab = getattr(self, name)
            if tab is None:
                continue
            st, val = (np.asarray(x, dtype=float) for x in tab)
            if st.ndim != 1 or st.shape != val.shape or st.size < 1:
                raise ValueError(f"{name} must be two 1-D sequences of equal length")
            if np.any(st <= 0) or np.any(np.diff(st) <= 0) or not np.all(np.isfinite(val)):
                raise ValueError(f"{name}: St must be > 0 and increasing, values finite")
            if np.any(val <= 0):
                raise ValueError(f"{name}: values must be > 0")
            object.__setattr__(self, name, (tuple(st.tolist()), tuple(val.tolist())))


def _table_interp(table, st):
    xs, ys = (np.asarray(t, dtype=float) for t in table)
    return np.interp(np.log(np.asarray(st, dtype=float)), np.log(xs), ys)


@dataclass(frozen=True)
class ZWWKernel(Kernel):
    """Zhou–Wexler–Wang bidisperse turbulent collision kernel with gyration-radius spheres.

    Γ(i, j) = 2πR²⟨|w_r|⟩g12 (seed Eq. 15), R = R_g(i) + R_g(j) (Eq. 13), each agglomerate
    with its own response time τ_A (``structure.response_time_model``) and St = τ_A/τ_k.
    """

    turbulence: Turbulence
    structure: AgglomerateModel
    options: ZWWOptions = field(default_factory=ZWWOptions)
    name: str = field(default="zww", init=False)

    @classmethod
    def for_scene(
        cls,
        scene: Scene,
        chi: float = 1.64,
        fractal_dimension: float = 1.64,
        response_time_model: str = "mass-gyration",
        **options: Any,
    ) -> ZWWKernel:
        """ZWW kernel for a :class:`~smolagg.params.Scene`; ``options`` go to ZWWOptions."""
        st = _structure_for_scene(scene, chi, fractal_dimension, response_time_model)
        return cls(scene.turbulence, st, ZWWOptions(**options))

    # -- pieces -------------------------------------------------------------------------------
    def stokes(self, size) -> np.ndarray:
        """St_A = τ_A/τ_k [-]."""
        return self.structure.response_time(size) / self.turbulence.kolmogorov_time

    def _g11(self, st, collision_radius):
        o, t = self.options, self.turbulence
        if o.g11_model == "onishi":
            return rdf_onishi(st, t.re_lambda)
        if o.g11_model == "none":
            return np.ones_like(np.asarray(st, dtype=float))
        if o.g11_model == "tabulated":
            return _table_interp(o.g11_table, st)
        g = rdf_reade_collins(st, collision_radius / t.kolmogorov_length)
        if o.g11_model == "reade-collins-relambda":
            g = 1.0 + (t.re_lambda / 54.0) * (g - 1.0)
        return g

    def _mean_velocity(self, r, tau_i, tau_j):
        t, o = self.turbulence, self.options
        s = shear_variance(r, t.dissipation_rate, t.kinematic_viscosity)
        a = accelerative_variance(
            tau_i,
            tau_j,
            t.u_rms,
            t.eddy_turnover_time,
            t.kolmogorov_velocity,
            o.accel_factor,
            o.gamma_times_psi,
        )
        return mean_radial_velocity(s, a)

    def _velocity_correction(self, st_i, st_j):
        tab = self.options.velocity_table
        if tab is None:
            return 1.0
        st_bar = np.sqrt(st_i * st_j)
        t = self.turbulence
        r0 = 2.0 * self.structure.primary_radius
        tau_bar = st_bar * t.kolmogorov_time
        model = self._mean_velocity(r0, tau_bar, tau_bar) / (
            SQRT_2_OVER_PI * np.sqrt(shear_variance(r0, t.dissipation_rate, t.kinematic_viscosity))
        )
        return _table_interp(tab, st_bar) / model

    def parts(self, i, j) -> dict[str, np.ndarray]:
        """All intermediate quantities for sizes (i, j): R, τ, St, ψ, ⟨|w_r|⟩, g11, g22, g12, Γ."""
        a = real_sizes("i", i)
        b = real_sizes("j", j)
        a, b = np.broadcast_arrays(a, b)
        return self._pairs(*self._per_size(a), *self._per_size(b))

    def collision_sphere_radius(self, size) -> np.ndarray:
        """R_c(A) [m]: r_p for A = 1, k R_g(A) for A ≥ 2 (``collision_radius_factor``)."""
        r = self.structure.radius(size)
        k = self.options.collision_radius_factor
        if k == 1.0:
            return r
        return np.where(np.asarray(size) >= 2, k * r, r)

    def _per_size(self, size):
        """(R_c, τ_A, St_A, g11 or None if it depends on the pair's R)."""
        r = self.collision_sphere_radius(size)
        tau = self.structure.response_time(size)
        st = tau / self.turbulence.kolmogorov_time
        pair_dependent = self.options.g11_model.startswith("reade-collins")
        return r, tau, st, None if pair_dependent else self._g11(st, None)

    def _pairs(self, r_i, tau_i, st_i, g_i, r_j, tau_j, st_j, g_j):
        r = r_i + r_j
        psi = inertia_ratio(tau_i, tau_j)
        w = self._mean_velocity(r, tau_i, tau_j) * self._velocity_correction(st_i, st_j)
        g11 = self._g11(st_i, r) if g_i is None else g_i
        g22 = self._g11(st_j, r) if g_j is None else g_j
        g12 = rdf_bidisperse(g11, g22, psi, self.options.g12_mode)
        gamma = self.options.kernel_scale * zww_kernel_from_parts(r, w, g12)
        return {
            "collision_radius": r,
            "tau_i": tau_i,
            "tau_j": tau_j,
            "St_i": st_i,
            "St_j": st_j,
            "psi": psi,
            "mean_radial_velocity": w,
            "g11": g11,
            "g22": g22,
            "g12": g12,
            "kernel": gamma,
        }

    def _evaluate(self, i, j):
        return self._pairs(*self._per_size(i), *self._per_size(j))["kernel"]

    def matrix(self, n: int, *, compiled: bool = True) -> np.ndarray:
        """The symmetric (n, n) matrix for sizes 1..n [m³/s]. ``compiled`` uses the numba pair
        loop of :mod:`smolagg._kernels_numba` where the options allow it (per-size g11, no
        velocity table); otherwise numpy on the (n, n) grid (the reference)."""
        if int(n) != n or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        per = self._per_size(np.arange(1, int(n) + 1, dtype=float))
        o, t = self.options, self.turbulence
        if compiled and per[3] is not None and o.velocity_table is None:
            from smolagg._kernels_numba import zww_matrix

            gamma_0 = kk_time_scale_ratio(t.u_rms, t.kolmogorov_velocity)
            m = zww_matrix(
                per[0],
                per[1],
                np.asarray(per[3], dtype=float),
                t.eddy_turnover_time,
                gamma_0,
                o.gamma_times_psi,
                o.accel_factor * t.u_rms**2,
                t.dissipation_rate / (15.0 * t.kinematic_viscosity),
                o.g12_mode == "normalised",
            )
            return m if o.kernel_scale == 1.0 else o.kernel_scale * m
        col = [None if x is None else x[:, None] for x in per]
        row = [None if x is None else x[None, :] for x in per]
        m = self._pairs(*col, *row)["kernel"]
        return 0.5 * (m + m.T)

    def describe(self):
        o = self.options
        return {
            "kernel": self.name,
            **_turbulence_meta(self.turbulence),
            **_structure_meta(self.structure),
            "accel_factor": o.accel_factor,
            "g11_model": o.g11_model,
            "g12_mode": o.g12_mode,
            "gamma_times_psi": o.gamma_times_psi,
            "g11_table": o.g11_table,
            "velocity_table": o.velocity_table,
            "collision_radius_factor": o.collision_radius_factor,
            "kernel_scale": o.kernel_scale,
        }

    def with_options(self, **changes: Any) -> ZWWKernel:
        """A copy with some :class:`ZWWOptions` changed."""
        return replace(self, options=replace(self.options, **changes))


def monomer_kernel_ratio(kernel: ZWWKernel) -> float:
    """Γ(1, 1)/Γ0 [-]: the monomer ZWW kernel over Saffman–Turner at R = 2r_p."""
    t = kernel.turbulence
    g0 = saffman_turner(
        2.0 * kernel.structure.primary_radius, t.dissipation_rate, t.kinematic_viscosity
    )
    return float(kernel(1, 1) / g0)


__all__ = [
    "G11_MODELS",
    "AbrahamsonKernel",
    "AdditiveKernel",
    "ConstantKernel",
    "Kernel",
    "ProductKernel",
    "SaffmanTurnerKernel",
    "StickingKernel",
    "ZWWKernel",
    "ZWWOptions",
    "accelerative_variance",
    "inertia_ratio",
    "mean_radial_velocity",
    "monomer_kernel_ratio",
    "rdf_bidisperse",
    "rdf_onishi",
    "rdf_reade_collins",
    "rho12",
    "saffman_turner",
    "shear_variance",
    "zww_kernel_from_parts",
]
