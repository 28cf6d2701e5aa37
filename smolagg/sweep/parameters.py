"""Design parameters of a sweep: names, how a value is put into ``DesignInputs``, and the
marginal distribution (or grid values) each varied parameter is drawn from.

A parameter is named by its scene-file table and field, the same names a scene file uses:
``particles.surface_energy`` [J/m²], ``particles.youngs_modulus`` [Pa], ``particles.damping``
[-], ``turbulence.dissipation_rate`` [m²/s³], ``scene.number_density`` [1/m³], ``run.theta``
[-], ``kernel.accel_factor`` [-] … (see ``docs/sweep.md`` for the full list and the rules).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from smolagg.design import DesignInputs
from smolagg.kernels import ZWWOptions
from smolagg.params import Fluid, Particles, Turbulence

#: Tables of a parameter name and the dataclass fields they accept.
_RUN_FIELDS = {f.name for f in dataclasses.fields(DesignInputs)} - {
    "scene",
    "kernel_options",
    "chi",
    "fractal_dimension",
    "response_time_model",
}
_KERNEL_FIELDS = {"chi", "fractal_dimension", "response_time_model"} | {
    f.name for f in dataclasses.fields(ZWWOptions)
}
TABLES: dict[str, set[str]] = {
    "fluid": {f.name for f in dataclasses.fields(Fluid)},
    "particles": {f.name for f in dataclasses.fields(Particles)},
    "turbulence": {f.name for f in dataclasses.fields(Turbulence)} | {"re_lambda"},
    "scene": {"number_density"},
    "kernel": _KERNEL_FIELDS,
    "run": _RUN_FIELDS,
}
#: Fields a sweep fixes itself (the outputs table chooses the times), so they cannot vary.
FIXED_BY_SWEEP = {"run.n_times", "run.snapshot_times", "run.estimate_error"}
#: Integer-valued fields: sampled values are rounded.
INTEGER_FIELDS = {"run.sizes"}


def check_name(name: str) -> tuple[str, str]:
    """Split ``table.field`` and check it names a parameter; return (table, field)."""
    table, _, fld = str(name).partition(".")
    if table not in TABLES or fld not in TABLES[table]:
        valid = ", ".join(f"{t}.<{'|'.join(sorted(TABLES[t]))}>" for t in TABLES)
        raise ValueError(f"unknown sweep parameter {name!r}; valid: {valid}")
    if name in FIXED_BY_SWEEP:
        raise ValueError(f"parameter {name!r} is set by the sweep's [outputs] table")
    return table, fld


def apply_parameters(inputs: DesignInputs, values: Mapping[str, Any]) -> DesignInputs:
    """Return ``inputs`` with the named parameters set (SI values, names as in a scene file).

    Changing the fluid's viscosity or density carries ν = μ/ρ_f over to the turbulence (u′
    kept); ``turbulence.dissipation_rate`` keeps u′ (so Re_λ changes); ``turbulence.re_lambda``
    sets u′ from Re_λ, ε and ν.
    """
    groups: dict[str, dict[str, Any]] = {t: {} for t in TABLES}
    for name, value in values.items():
        table, fld = check_name(name)
        if name in INTEGER_FIELDS:
            value = round(float(value))
        elif isinstance(value, np.generic):
            value = value.item()
        groups[table][fld] = value
    scene = inputs.scene
    fluid = dataclasses.replace(scene.fluid, **groups["fluid"]) if groups["fluid"] else scene.fluid
    turb_changes = dict(groups["turbulence"])
    turbulence = scene.turbulence
    if groups["fluid"]:
        turb_changes.setdefault("kinematic_viscosity", fluid.kinematic_viscosity)
    re_lambda = turb_changes.pop("re_lambda", None)
    if turb_changes:
        turbulence = dataclasses.replace(turbulence, **turb_changes)
    if re_lambda is not None:
        turbulence = Turbulence.from_re_lambda(
            re_lambda,
            turbulence.dissipation_rate,
            turbulence.kinematic_viscosity,
            turbulence.integral_time,
        )
    particles = scene.particles
    if groups["particles"]:
        particles = dataclasses.replace(particles, **groups["particles"])
    scene_changes: dict[str, Any] = dict(groups["scene"])
    if fluid is not scene.fluid:
        scene_changes["fluid"] = fluid
    if turbulence is not scene.turbulence:
        scene_changes["turbulence"] = turbulence
    if particles is not scene.particles:
        scene_changes["particles"] = particles
    changes: dict[str, Any] = dict(groups["run"])
    if scene_changes:
        changes["scene"] = dataclasses.replace(scene, **scene_changes)
    kernel = dict(groups["kernel"])
    for key in ("chi", "fractal_dimension", "response_time_model"):
        if key in kernel:
            changes[key] = kernel.pop(key)
    if kernel:
        changes["kernel_options"] = {**inputs.kernel_options, **kernel}
    return dataclasses.replace(inputs, **changes) if changes else inputs


# --------------------------------------------------------------------------------------------
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "lognormal", "triangular")


@dataclass(frozen=True)
class Parameter:
    """One varied parameter.

    Parameters
    ----------
    name : ``table.field`` (see the module docstring), in SI units
    distribution : for sampled sweeps, one of ``DISTRIBUTIONS`` (default ``"uniform"``):
        ``uniform``/``loguniform`` on ``range``; ``normal`` with ``mean``, ``std``
        (truncated to ``range`` if given); ``lognormal`` with ``median`` and ``sigma`` (the
        standard deviation of ln x); ``triangular`` on ``range`` with ``mode``
    range : (low, high)
    mean, std, median, sigma, mode : distribution parameters
    values : explicit grid values (grid sweeps)
    num : number of grid values on ``range`` (grid sweeps; spaced logarithmically if ``log``)
    log : logarithmic spacing of grid values
    """

    name: str
    distribution: str = "uniform"
    range: tuple[float, float] | None = None
    mean: float | None = None
    std: float | None = None
    median: float | None = None
    sigma: float | None = None
    mode: float | None = None
    values: tuple[float, ...] | None = None
    num: int | None = None
    log: bool = False

    def __post_init__(self) -> None:
        check_name(self.name)
        where = f"parameter {self.name!r}"
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(
                f"{where}: distribution must be one of {', '.join(DISTRIBUTIONS)}; "
                f"got {self.distribution!r}"
            )
        if self.range is not None:
            lo, hi = (float(x) for x in self.range)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"{where}: range must be [low, high] with low < high")
            if (self.log or self.distribution == "loguniform") and lo <= 0:
                raise ValueError(f"{where}: a logarithmic range needs low > 0")
            object.__setattr__(self, "range", (lo, hi))
        if self.values is not None:
            vals = tuple(float(v) for v in self.values)
            if not vals or not all(math.isfinite(v) for v in vals):
                raise ValueError(f"{where}: values must be a non-empty list of numbers")
            object.__setattr__(self, "values", vals)
        if self.num is not None and (int(self.num) != self.num or self.num < 1):
            raise ValueError(f"{where}: num must be an integer >= 1")

    # -- grids --------------------------------------------------------------------------------
    def grid_values(self) -> np.ndarray:
        """The values of a grid sweep: ``values``, or ``num`` points on ``range``."""
        if self.values is not None:
            return np.asarray(self.values, dtype=float)
        if self.range is None or self.num is None:
            raise ValueError(
                f"parameter {self.name!r}: a grid needs values = [...] or range and num"
            )
        lo, hi = self.range
        if self.num == 1:
            return np.array([math.sqrt(lo * hi) if self.log else 0.5 * (lo + hi)])
        if self.log:
            return np.geomspace(lo, hi, int(self.num))
        return np.linspace(lo, hi, int(self.num))

    # -- sampled sweeps -----------------------------------------------------------------------
    def frozen(self) -> Any:
        """The ``scipy.stats`` frozen distribution of the parameter."""
        where = f"parameter {self.name!r}"
        d = self.distribution
        if self.values is not None:
            raise ValueError(f"{where}: values = [...] is for grid sweeps only")
        if d in ("uniform", "loguniform", "triangular"):
            if self.range is None:
                raise ValueError(f"{where}: distribution {d!r} needs range = [low, high]")
            lo, hi = self.range
            if d == "uniform":
                return stats.uniform(loc=lo, scale=hi - lo)
            if d == "loguniform":
                return stats.loguniform(lo, hi)
            if self.mode is None or not lo <= self.mode <= hi:
                raise ValueError(f"{where}: triangular needs mode in range")
            return stats.triang(c=(self.mode - lo) / (hi - lo), loc=lo, scale=hi - lo)
        if d == "normal":
            if self.mean is None or self.std is None or not self.std > 0:
                raise ValueError(f"{where}: normal needs mean and std > 0")
            if self.range is None:
                return stats.norm(loc=self.mean, scale=self.std)
            a, b = ((x - self.mean) / self.std for x in self.range)
            return stats.truncnorm(a, b, loc=self.mean, scale=self.std)
        if self.median is None or not self.median > 0 or self.sigma is None or not self.sigma > 0:
            raise ValueError(f"{where}: lognormal needs median > 0 and sigma > 0")
        return stats.lognorm(s=self.sigma, scale=self.median)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map points u ∈ (0, 1) of the unit interval to parameter values (inverse CDF)."""
        return np.asarray(self.frozen().ppf(u), dtype=float)

    def typical(self) -> float:
        """A representative value (grid: first value; sampled: the median)."""
        if self.values is not None or self.num is not None:
            return float(self.grid_values()[0])
        return float(self.frozen().median())

    @classmethod
    def from_mapping(cls, name: str, data: Any) -> Parameter:
        """From a ``[parameters]`` entry: a table of the fields above, or a list of values."""
        if isinstance(data, list):
            return cls(name=name, values=tuple(data))
        if not isinstance(data, Mapping):
            raise ValueError(f"parameter {name!r}: expected a table or a list of values")
        known = {f.name for f in dataclasses.fields(cls)} - {"name"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(
                f"parameter {name!r}: unknown key(s) {', '.join(unknown)}; "
                f"valid: {', '.join(sorted(known))}"
            )
        d = dict(data)
        for key in ("range", "values"):
            if key in d:
                if not isinstance(d[key], list | tuple):
                    raise ValueError(f"parameter {name!r}: {key} must be a list")
                d[key] = tuple(d[key])
        if "range" in d and len(d["range"]) != 2:
            raise ValueError(f"parameter {name!r}: range must be [low, high]")
        return cls(name=name, **d)
