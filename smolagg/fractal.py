"""Agglomerate structure: gyration radius (seed Eq. 13), its (χ, D_f) fit, mass and response time.

The paper substitutes R_g for r_p "in all quantities of Eq. (15)". For the collision radius
that is unambiguous, R_ij = R_g(i) + R_g(j); for the agglomerate's response time (hence its
Stokes number in the ZWW kernel) several readings exist. They are offered as named models:

``"mass-gyration"`` (default)
    τ_A = A m_1/(6π μ R_g(A)): the agglomerate's true mass A·m_1 with Stokes drag on a sphere
    of radius R_g. For the open agglomerates of the paper (D_f ≈ 1.6–1.7 < 2) the hydrodynamic
    (mobility) radius is close to R_g, and the mass is exactly A·m_1, so this is the physical
    reading; it gives τ_A/τ_p = A r_p/R_g(A) = χ^{1/D_f} A^{1−1/D_f} for A ≥ 3.
``"solid-sphere"``
    τ_A = 2ρ_p R_g²/(9μ): the literal substitution of R_g for r_p in τ_p = 2ρ_p r_p²/(9μ),
    i.e. a solid sphere of radius R_g (it overestimates the mass for D_f < 3).
``"primary"``
    τ_A = τ_p: the agglomerate keeps the primary's response time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smolagg._checks import choice, positive, sizes_array

#: The paper's structure at St_k = 5.8 (Fig. 2c): χ = 1.64, D_f = 1.64.
PAPER_CHI = 1.64
PAPER_FRACTAL_DIMENSION = 1.64
#: R_g(2)/r_p = √1.6 (Waldner et al. 2005, seed Sec. III A).
DIMER_GYRATION_RATIO = math.sqrt(1.6)

RESPONSE_TIME_MODELS = ("mass-gyration", "solid-sphere", "primary")


def real_sizes(name: str, values) -> np.ndarray:
    """Agglomerate sizes as floats ≥ 1 (the sectional solver uses non-integer sizes)."""
    a = np.asarray(values, dtype=float)
    if a.size and (not np.all(np.isfinite(a)) or np.any(a < 1.0)):
        raise ValueError(f"{name} must contain agglomerate sizes >= 1 (finite)")
    return a


def gyration_radius(
    size,
    primary_radius: float,
    chi: float = PAPER_CHI,
    fractal_dimension: float = PAPER_FRACTAL_DIMENSION,
) -> np.ndarray:
    """Gyration radius R_g(A) [m] of agglomerates of ``size`` A primaries. Seed Eq. (13).

    R_g(1) = r_p, R_g(2) = √1.6 r_p, R_g(A) = r_p (A/χ)^{1/D_f} for A ≥ 3. Non-integer sizes
    (sectional grids) are interpolated linearly between the fixed points A = 1, 2, 3 and follow
    Eq. (13) from A = 3 on.

    Parameters
    ----------
    size : array_like, A ≥ 1 [-]
    primary_radius : r_p [m]
    chi : χ [-], prefactor of Eq. (13)
    fractal_dimension : D_f [-], in (0, 3]
    """
    a = real_sizes("size", size)
    r_p = positive("primary_radius", primary_radius, "m")
    chi = positive("chi", chi)
    d_f = positive("fractal_dimension", fractal_dimension)
    if d_f > 3.0:
        raise ValueError(f"fractal_dimension must be in (0, 3], got {d_f!r}")
    ratio = (np.maximum(a, 3.0) / chi) ** (1.0 / d_f)
    r3 = (3.0 / chi) ** (1.0 / d_f)
    low = np.interp(a, [1.0, 2.0, 3.0], [1.0, DIMER_GYRATION_RATIO, r3])
    return r_p * np.where(a < 3.0, low, ratio)


def agglomerate_mass(size, primary_mass: float) -> np.ndarray:
    """M_A = A m_1 [kg]."""
    return real_sizes("size", size) * positive("primary_mass", primary_mass, "kg")


def agglomerate_response_time(
    size,
    primary_radius: float,
    particle_density: float,
    dynamic_viscosity: float,
    chi: float = PAPER_CHI,
    fractal_dimension: float = PAPER_FRACTAL_DIMENSION,
    model: str = "mass-gyration",
) -> np.ndarray:
    """Response time τ_A [s] of agglomerates of ``size`` A (see the module docstring).

    Parameters
    ----------
    size : array_like, A ≥ 1 [-]
    primary_radius : r_p [m]
    particle_density : ρ_p [kg/m³]
    dynamic_viscosity : μ [Pa s]
    chi, fractal_dimension : structure of Eq. (13) [-]
    model : ``"mass-gyration"`` (default), ``"solid-sphere"`` or ``"primary"``
    """
    choice("model", model, RESPONSE_TIME_MODELS)
    r_p = positive("primary_radius", primary_radius, "m")
    rho = positive("particle_density", particle_density, "kg/m^3")
    mu = positive("dynamic_viscosity", dynamic_viscosity, "Pa s")
    a = real_sizes("size", size)
    tau_p = 2.0 * rho * r_p**2 / (9.0 * mu)
    if model == "primary":
        return np.full_like(a, tau_p)
    rg = gyration_radius(a, r_p, chi, fractal_dimension)
    if model == "solid-sphere":
        return 2.0 * rho * rg**2 / (9.0 * mu)
    return tau_p * a * r_p / rg


@dataclass(frozen=True)
class AgglomerateModel:
    """Collision spheres and response times of agglomerates of primaries (r_p, ρ_p) in a fluid
    of viscosity μ, with structure (χ, D_f) and a response-time reading (module docstring).

    Parameters
    ----------
    primary_radius : r_p [m]
    particle_density : ρ_p [kg/m³]
    dynamic_viscosity : μ [Pa s]
    chi, fractal_dimension : Eq. (13) [-]
    response_time_model : ``"mass-gyration"`` (default), ``"solid-sphere"``, ``"primary"``
    """

    primary_radius: float
    particle_density: float
    dynamic_viscosity: float
    chi: float = PAPER_CHI
    fractal_dimension: float = PAPER_FRACTAL_DIMENSION
    response_time_model: str = "mass-gyration"

    def __post_init__(self) -> None:
        positive("primary_radius", self.primary_radius, "m")
        positive("particle_density", self.particle_density, "kg/m^3")
        positive("dynamic_viscosity", self.dynamic_viscosity, "Pa s")
        positive("chi", self.chi)
        d_f = positive("fractal_dimension", self.fractal_dimension)
        if d_f > 3.0:
            raise ValueError(f"fractal_dimension must be in (0, 3], got {d_f!r}")
        choice("response_time_model", self.response_time_model, RESPONSE_TIME_MODELS)

    @property
    def primary_response_time(self) -> float:
        """τ_p = 2ρ_p r_p²/(9μ) [s]."""
        return 2.0 * self.particle_density * self.primary_radius**2 / (9.0 * self.dynamic_viscosity)

    def radius(self, size) -> np.ndarray:
        """Collision-sphere radius R_g(A) [m] (Eq. 13)."""
        return gyration_radius(size, self.primary_radius, self.chi, self.fractal_dimension)

    def response_time(self, size) -> np.ndarray:
        """Agglomerate response time τ_A [s]."""
        return agglomerate_response_time(
            size,
            self.primary_radius,
            self.particle_density,
            self.dynamic_viscosity,
            self.chi,
            self.fractal_dimension,
            self.response_time_model,
        )


@dataclass(frozen=True)
class FractalFit:
    """Least-squares fit of Eq. (13), log(R_g/r_p) = (log A − log χ)/D_f, for A ≥ 3.

    Attributes
    ----------
    chi, fractal_dimension : best fit χ and D_f [-]
    chi_error, fractal_dimension_error : one-standard-deviation uncertainties [-]
    r_squared : coefficient of determination in log space [-]
    n_samples : number of (A, R_g) samples used
    """

    chi: float
    fractal_dimension: float
    chi_error: float
    fractal_dimension_error: float
    r_squared: float
    n_samples: int


def fit_fractal_structure(size, gyration_radii, primary_radius: float) -> FractalFit:
    """Fit (χ, D_f) of Eq. (13) to samples (A, R_g) with A ≥ 3 (smaller sizes are ignored,
    since R_g(1), R_g(2) are fixed by definition).

    Ordinary least squares of y = log(R_g/r_p) on x = log A: y = s x + c with s = 1/D_f and
    c = −log(χ)/D_f; the uncertainties follow from the parameter covariance by the delta
    method: σ_Df = σ_s/s², and log χ = −c/s.

    Parameters
    ----------
    size : array_like of int [-]
    gyration_radii : array_like [m], same shape
    primary_radius : r_p [m]
    """
    a = sizes_array("size", size).astype(float).ravel()
    rg = np.asarray(gyration_radii, dtype=float).ravel()
    if rg.shape != a.shape:
        raise ValueError("gyration_radii must have the same shape as size")
    r_p = positive("primary_radius", primary_radius, "m")
    keep = a >= 3
    if not np.all(np.isfinite(rg[keep])) or np.any(rg[keep] <= 0):
        raise ValueError("gyration_radii must be finite and > 0 for sizes >= 3")
    x = np.log(a[keep])
    y = np.log(rg[keep] / r_p)
    n = x.size
    if n < 3 or np.ptp(x) == 0:
        raise ValueError("need samples at >= 2 distinct sizes >= 3 (and >= 3 samples) to fit")
    design = np.column_stack([x, np.ones(n)])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    s, c = coef
    if s <= 0:
        raise ValueError("R_g does not grow with A in these samples: no fractal fit")
    resid = y - design @ coef
    dof = max(n - 2, 1)
    sigma2 = float(resid @ resid) / dof
    cov = sigma2 * np.linalg.inv(design.T @ design)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 1.0
    d_f = 1.0 / s
    log_chi = -c / s
    # gradient of log χ = −c/s w.r.t. (s, c)
    g = np.array([c / s**2, -1.0 / s])
    var_log_chi = float(g @ cov @ g)
    chi = math.exp(log_chi)
    return FractalFit(
        chi=chi,
        fractal_dimension=d_f,
        chi_error=chi * math.sqrt(max(var_log_chi, 0.0)),
        fractal_dimension_error=math.sqrt(max(cov[0, 0], 0.0)) / s**2,
        r_squared=r2,
        n_samples=n,
    )
