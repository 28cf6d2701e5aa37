"""The engineering design call: from a scene to the agglomerate evolution (the main job).

``design_call(DesignInputs(...))`` builds the ZWW agglomeration kernel with gyration-radius
collision spheres (seed Eqs. 12, 13, 15), the sticking probability Θ(Ad_n) (Eqs. 20, 21, or a
given Θ), integrates the Smoluchowski equation (Eq. 11) and reduces the result to what a
designer reads: κ(t) of the exponential scaling (Eq. 14), mean sizes, the fraction of
primaries in agglomerates, the paper's effective collision kernel Γ(t)/Γ0, Θ and its regime,
and the solver's bookkeeping (mass defect, truncation loss and flux, error estimate, run time).

The paper's effective kernel (Sec. III A) counts collisions between primaries regardless of
outcome, Γ(t) = 2ṅ_c/n0²; in the PBE the collision rate is ṅ_c = ½ Σ_ij Γ(i, j) n_i n_j with
the *collision* kernel Γ (sticking or not), so Γ(t)/Γ0 = Σ_ij Γ(i, j) n_i n_j/(n0² Γ0).

Choosing the model (``model="auto"``, the default). ``"paper"`` is the seed paper's a-priori
model: the ZWW kernel as published and Θ of Eq. (21) on the a-priori ⟨v_cn⟩ = (π/2)⟨|w_r|⟩.
``"calibrated"`` is the one the validation against the embedded DNS-DEM measured as the most
accurate without a DNS of one's own (``docs/validation.md``): the kernel factors of the
``dnsdem-128`` calibration at the scene's St_k, ⟨v_cn⟩ from the calibrated ratio to the
a-priori value, and Θ = P(v_cn < v_c) with the head-on critical velocity v_c of Eq. (18) and
the generalised gamma law of impact speeds (:mod:`smolagg.sticking_headon`). ``"auto"`` takes the
calibrated model inside the calibration's St_k and Re_λ range and the paper's outside it.
Given ``kernel_options`` override the calibrated factors one by one; a given Θ or ⟨v_cn⟩
replaces the model's.

Choosing the solver (``solver="auto"``, the default). Sizes up to :data:`DENSE_SIZE_LIMIT` go
to the discrete solver on 1..N, larger N to the low-rank large-N solver. When the truncation
loss (primaries carried past the largest resolved size) at t_end passes ``loss_tolerance``,
the call grows the size range itself: it re-solves on a sectional grid that is exact up to
size 16 and geometric up to :data:`GROWN_SIZE_RANGE` primaries, and says so. If the loss
still passes the tolerance, the kernel gels: the lost primaries sit in agglomerates larger
than any resolved size, the loss time barely moves with the range, and the result carries a
gelation caveat (the fraction in agglomerates is then a lower bound). A forced ``solver``
("discrete", "sectional", "fast") is used as given.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import logging
import math
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from smolagg._checks import (
    boolean,
    choice,
    in_closed_interval,
    in_open_interval,
    integer,
    non_negative,
    positive,
)
from smolagg._jit import compile_clock
from smolagg.distribution import kappa_from_number
from smolagg.kernels import ZWWKernel, ZWWOptions
from smolagg.params import Fluid, Particles, Scene, Turbulence, from_mapping, plausibility
from smolagg.pbe.breakage import Breakage, collision_breakage_matrix
from smolagg.units import PAPER_UNITS, parse_time
from smolagg.validity import ModelErrorEstimate, model_error

log = logging.getLogger(__name__)

__all__ = [
    "DENSE_SIZE_LIMIT",
    "GROWN_SIZE_RANGE",
    "MODELS",
    "SOLVERS",
    "DesignInputs",
    "DesignPoint",
    "DesignResult",
    "DesignSolution",
    "check_kernel_model",
    "design_call",
    "design_point",
    "effective_kernel_ratio",
    "kappa_from_number",
    "plot_distributions",
    "plot_kappa",
    "summary_markdown",
]

#: The paper's output times for Fig. 4 in its time unit T0.
PAPER_SNAPSHOTS_T0 = (5.0, 10.0, 15.0, 20.0)
#: Default snapshot times as fractions of t_end.
SNAPSHOT_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
#: Fraction n/n0 below which the paper ignores the sparse tail in κ fits.
TAIL_CUTOFF = 3e-3
#: Solver choices of a design call.
SOLVERS = ("auto", "discrete", "sectional", "fast")
#: Model choices of a design call (module docstring).
MODELS = ("auto", "paper", "calibrated")
#: Named laws for the breakage efficiency β (:mod:`smolagg.breakage`).
BREAKAGE_LAWS = ("head-on",)
#: β of the calibrated model's head-on law below which the call solves without breakage (at
#: St_k = 5.8, Ad = 13 β = 0.049 moves κ by 0.2 %; at Ad = 64 β is ~1e-5), so that a
#: strong-adhesion call keeps every solver and the grown size range.
NEGLIGIBLE_BREAKAGE = 1e-3
#: Largest N the ``auto`` choice gives to the dense discrete solver.
DENSE_SIZE_LIMIT = 2000
#: Largest N whose discrete kernel matrix is kept for the next call (8 of them: 2.6 MB).
CACHED_MATRIX_SIZES = 200
#: Largest N the discrete solver accepts: its kernel matrix, Jacobian and Newton matrices take
#: about 5 N² doubles (10⁴ sizes: 4 GB).
DISCRETE_SIZE_MAX = 10_000
#: Largest N of the low-rank solver.
FAST_SIZE_MAX = 2**20
#: Largest size [primaries] of the grown (sectional) range; ratio √2 past size 16 keeps it
#: under 100 states, on the fast dense path of the integrator.
GROWN_SIZE_RANGE = 1e6
GROWN_RATIO = 2**0.5
#: Longest t_end in monomer collision times 1/(n0 Γ0): past it the answer is the long-time
#: limit, and an integrator asked to go there returns nothing useful.
MAX_COLLISION_TIMES = 1e7
#: Significant digits of output times (no 3.0000000000000004e-05 in the tables).
TIME_DIGITS = 12

_STRUCTURE_KEYS = ("chi", "fractal_dimension", "response_time_model")
_RESPONSE_TIME_MODELS = ("mass-gyration", "solid-sphere", "primary")


def check_kernel_model(
    chi: object, fractal_dimension: object, response_time_model: object, options: object
) -> dict[str, Any]:
    """Validate the kernel model of Eq. (13) and the ZWW options; return the options dict.

    χ ∈ [0.1, 10] and D_f ∈ [1, 3] (Eq. 13: a fractal of dimension D_f in three dimensions,
    prefactor of order one); the options must be :class:`~smolagg.kernels.ZWWOptions` fields.
    """
    in_closed_interval("chi", chi, 0.1, 10.0)
    in_closed_interval("fractal_dimension", fractal_dimension, 1.0, 3.0)
    choice("response_time_model", response_time_model, _RESPONSE_TIME_MODELS)
    if not isinstance(options, dict):
        raise ValueError(f"kernel_options must be a mapping, got {type(options).__name__}")
    valid = {f.name for f in dataclasses.fields(ZWWOptions)}
    unknown = sorted(set(options) - valid)
    if unknown:
        raise ValueError(
            f"unknown kernel option(s): {', '.join(map(str, unknown))}; valid: "
            f"{', '.join(sorted(valid | set(_STRUCTURE_KEYS)))}"
        )
    ZWWOptions(**options)
    return dict(options)


def _clean_times(t: np.ndarray) -> np.ndarray:
    """Round times to :data:`TIME_DIGITS` significant digits (removes float noise)."""
    return np.array([float(f"{x:.{TIME_DIGITS}g}") for x in np.asarray(t, dtype=float)])


@dataclass(frozen=True)
class DesignInputs:
    """What a design call needs. Times in seconds, concentrations per m³ (SI).

    Parameters
    ----------
    scene : the physical scene (default ``Scene.paper()``: St_k = 5.8, Ad = 64)
    sizes : N, largest resolved agglomerate size (default 50, the paper's i_C)
    t_end : end time [s] (default 20 T0 = 2 ms, the paper's t = 20)
    n_times : number of output times on [0, t_end] (default 201)
    snapshot_times : times [s] at which size distributions are reported; default ``None``:
        ¼, ½, ¾ and all of t_end (for the paper default 5, 10, 15, 20 T0)
    theta : sticking probability Θ ∈ [0, 1]; ``None`` (default) uses Eq. (21) with Ad_n from
        ``mean_normal_velocity`` (measured) or from the a-priori estimate
    mean_normal_velocity : measured ⟨v_cn⟩ [m/s] for Ad_n (Eq. 20), optional
    breakage_efficiency : β ∈ [0, 1], the share of hits on an agglomerate that break one of its
        bonds (collision-induced breakage, :mod:`smolagg.pbe.breakage`), or ``"head-on"``: the
        a-priori law of :mod:`smolagg.breakage` at the call's ⟨v_cn⟩ and impact-speed law;
        0: none, as in the paper's Eq. (11). Default ``None``: the model's — none for the
        paper's, the head-on law for the calibrated one where its β passes
        :data:`NEGLIGIBLE_BREAKAGE` and the discrete solver takes the call. A given β > 0 needs
        the discrete solver
    bond_failure_rate : S [1/s], the spontaneous failure rate of one bond (default 0)
    chi, fractal_dimension : structure of Eq. (13) [-], χ ∈ [0.1, 10], D_f ∈ [1, 3]
    response_time_model : agglomerate response-time reading (:mod:`smolagg.fractal`)
    kernel_options : :class:`~smolagg.kernels.ZWWOptions` fields (over the model's)
    model : one of :data:`MODELS` (module docstring); default ``"auto"``: the DNS-DEM
        calibrated model inside its St_k and Re_λ range, the paper's a-priori model outside
    solver : one of :data:`SOLVERS` (module docstring); default ``"auto"``
    loss_tolerance : largest acceptable truncation loss at t_end [-] (default 1 %)
    method, truncation, rtol, atol : integrator settings (:func:`smolagg.solvers.solve_pbe`)
    estimate_error : also solve at 10× tighter tolerance to estimate the error (default True)
    defaults_used : the scene-file values that fell back to defaults (set by
        :meth:`from_mapping`; listed in the report)
    """

    scene: Scene = field(default_factory=Scene.paper)
    sizes: int = 50
    t_end: float = 20.0 * PAPER_UNITS.time
    n_times: int = 201
    snapshot_times: tuple[float, ...] | None = None
    theta: float | None = None
    mean_normal_velocity: float | None = None
    breakage_efficiency: float | str | None = None
    bond_failure_rate: float = 0.0
    chi: float = 1.64
    fractal_dimension: float = 1.64
    response_time_model: str = "mass-gyration"
    kernel_options: dict[str, Any] = field(default_factory=dict)
    model: str = "auto"
    solver: str = "auto"
    loss_tolerance: float = 0.01
    method: str = "cvode"
    truncation: str = "drop"
    rtol: float = 1e-8
    atol: float = 1e-12
    estimate_error: bool = True
    defaults_used: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        from smolagg.solvers import METHODS

        if not isinstance(self.scene, Scene):
            raise ValueError("scene must be a smolagg.params.Scene")
        for problem in plausibility(self.scene, errors_only=True):
            raise ValueError(problem)
        choice("solver", self.solver, SOLVERS)
        top = FAST_SIZE_MAX if self.solver in ("auto", "fast") else DISCRETE_SIZE_MAX
        if self.solver == "discrete":
            n = integer("sizes", self.sizes, 2)
            if n > DISCRETE_SIZE_MAX:
                gb = 5 * 8 * n**2 / 1e9
                raise ValueError(
                    f"sizes = {n} needs about {gb:.3g} GB for the discrete solver's dense kernel "
                    f"and Newton matrices; sizes must be in [2, {DISCRETE_SIZE_MAX}] for "
                    "solver='discrete' (use solver='auto' or 'fast' for larger N)"
                )
        object.__setattr__(self, "sizes", integer("sizes", self.sizes, 2, top))
        t_end = positive("t_end", self.t_end, "s")
        ct = self.scene.collision_time
        if t_end > MAX_COLLISION_TIMES * ct:
            raise ValueError(
                f"t_end = {t_end:g} s is more than {MAX_COLLISION_TIMES:g} monomer collision "
                f"times 1/(n0 Γ0) = {ct:.3g} s: t_end must be in (0, "
                f"{MAX_COLLISION_TIMES * ct:.3g}] s"
            )
        object.__setattr__(self, "t_end", t_end)
        object.__setattr__(self, "n_times", integer("n_times", self.n_times, 2, 100_000))
        if self.snapshot_times is not None:
            try:
                snaps = tuple(positive("snapshot_times", t, "s") for t in self.snapshot_times)
            except TypeError:
                raise ValueError("snapshot_times must be a sequence of times [s]") from None
            if not snaps:
                raise ValueError("snapshot_times must hold at least one time (or be None)")
            if any(t > t_end * (1 + 1e-12) for t in snaps):
                raise ValueError(f"snapshot_times must lie in (0, t_end = {t_end:g} s]")
            if any(b <= a for a, b in itertools.pairwise(snaps)):
                raise ValueError("snapshot_times must be strictly increasing")
            object.__setattr__(self, "snapshot_times", snaps)
        if self.theta is not None:
            in_closed_interval("theta", self.theta, 0.0, 1.0)
        if self.mean_normal_velocity is not None:
            positive("mean_normal_velocity", self.mean_normal_velocity, "m/s")
        opts = check_kernel_model(
            self.chi, self.fractal_dimension, self.response_time_model, self.kernel_options
        )
        object.__setattr__(self, "kernel_options", opts)
        choice("model", self.model, MODELS)
        if self.model == "calibrated" and not _calibrated_options(self.scene):
            from smolagg.calibration import load_kernel_calibration

            cal = load_kernel_calibration()
            raise ValueError(
                "model='calibrated' needs a scene inside the calibration's range: St_k in "
                f"[{cal.stokes_range[0]:g}, {cal.stokes_range[1]:g}] and Re_lambda in "
                f"[{cal.re_lambda_range[0]:g}, {cal.re_lambda_range[1]:g}], got St_k = "
                f"{self.scene.stokes:.3g}, Re_lambda = {self.scene.turbulence.re_lambda:.3g}"
            )
        in_open_interval("loss_tolerance", self.loss_tolerance, 0.0, 1.0)
        choice("method", self.method, METHODS)
        choice("truncation", self.truncation, ("drop", "retain"))
        in_open_interval("rtol", self.rtol, 0.0, 0.1)
        in_open_interval("atol", self.atol, 0.0, 1e-3)
        boolean("estimate_error", self.estimate_error)
        if isinstance(self.breakage_efficiency, str):
            choice("breakage_efficiency", self.breakage_efficiency, BREAKAGE_LAWS)
        elif self.breakage_efficiency is not None:
            in_closed_interval("breakage_efficiency", self.breakage_efficiency, 0.0, 1.0)
        non_negative("bond_failure_rate", self.bond_failure_rate, "1/s")
        if self.breakage and not self.discrete_call:
            raise ValueError(
                "breakage (breakage_efficiency or bond_failure_rate > 0) needs the discrete "
                f"solver: solver must be 'auto' or 'discrete', sizes <= {DENSE_SIZE_LIMIT} and "
                "truncation='drop'"
            )
        if self.solver == "fast" and self.truncation != "drop":
            raise ValueError("the fast solver supports truncation='drop' only")
        if self.solver == "fast" and self.sizes < 1000:
            raise ValueError(f"solver='fast' needs sizes >= 1000, got {self.sizes}")
        if not all(isinstance(d, str) for d in self.defaults_used):
            raise ValueError("defaults_used must be a tuple of strings")
        object.__setattr__(self, "defaults_used", tuple(self.defaults_used))

    @property
    def resolved_model(self) -> str:
        """``"paper"`` or ``"calibrated"``: what ``model`` means for this scene."""
        if self.model == "auto":
            return "calibrated" if _calibrated_options(self.scene) else "paper"
        return self.model

    @property
    def breakage(self) -> bool:
        """Whether breakage was asked for (a β > 0, a breakage law, or S > 0); the model's own
        breakage (``breakage_efficiency=None``) is decided by the call."""
        b = self.breakage_efficiency
        law = isinstance(b, str)
        return law or (b is not None and b > 0) or self.bond_failure_rate > 0

    @property
    def discrete_call(self) -> bool:
        """Whether the call is one the discrete solver takes (where breakage can be solved)."""
        return (
            self.solver in ("auto", "discrete")
            and self.sizes <= DENSE_SIZE_LIMIT
            and self.truncation == "drop"
        )

    @property
    def output_snapshots(self) -> tuple[float, ...]:
        """The snapshot times [s]: the given ones, or ¼, ½, ¾ and all of t_end."""
        if self.snapshot_times is not None:
            return self.snapshot_times
        return tuple(_clean_times(np.array(SNAPSHOT_FRACTIONS) * self.t_end))

    @property
    def output_times(self) -> np.ndarray:
        """All output times [s]: n_times on [0, t_end] and the snapshots, float noise removed."""
        grid = np.linspace(0.0, self.t_end, self.n_times)
        return np.unique(_clean_times(np.concatenate([grid, self.output_snapshots])))

    # -- builders -----------------------------------------------------------------------------
    @classmethod
    def paper(cls, St_k: float = 5.8, Ad: float = 64.0, **changes: Any) -> DesignInputs:
        """The paper's default scene and settings (N = 50, t ≤ 20 T0)."""
        return cls(scene=Scene.paper(St_k=St_k, Ad=Ad), **changes)

    @classmethod
    def from_toml(cls, path: str | Path) -> DesignInputs:
        """Read a scene file (SI units). Tables: ``[fluid]``, ``[particles]``,
        ``[turbulence]`` (``u_rms`` or ``re_lambda``), ``[scene]`` (``number_density``),
        ``[kernel]`` (structure and ZWW options), ``[run]`` (sizes, t_end, n_times,
        snapshot_times, theta, mean_normal_velocity, solver, loss_tolerance, method,
        truncation, rtol, atol, estimate_error). Times are seconds, or strings with a unit
        (``"10 s"``, ``"20 T0"``, ``"5 ms"``). Unknown tables or keys are errors; values left
        out take the defaults, which the report lists."""
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"scene file not found: {p}")
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except UnicodeDecodeError:
            raise ValueError(f"{p}: not a text (UTF-8) file") from None
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{p}: not valid TOML ({exc})") from None
        return cls.from_mapping(data)

    @classmethod
    def from_mapping(cls, data: dict[str, Any]) -> DesignInputs:
        """Build from the nested mapping of a scene file (see :meth:`from_toml`)."""
        if not isinstance(data, dict):
            raise ValueError("a scene must be a mapping of tables")
        known = ("fluid", "particles", "turbulence", "scene", "kernel", "run")
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(
                f"unknown table(s) in scene file: {', '.join(unknown)}; valid: {', '.join(known)}"
            )
        for name in known:
            if name in data and not isinstance(data[name], dict):
                raise ValueError(
                    f"[{name}] must be a table of parameters, got {name} = {data[name]!r}"
                )
        defaults: list[str] = []
        fluid = from_mapping(Fluid, data.get("fluid", {}))
        defaults += _defaults_of(Fluid, data.get("fluid", {}), "fluid")
        particles = from_mapping(Particles, data.get("particles", {}))
        defaults += _defaults_of(Particles, data.get("particles", {}), "particles")
        t = dict(data.get("turbulence", {}))
        if "re_lambda" in t:
            if "u_rms" in t:
                raise ValueError("[turbulence]: give u_rms or re_lambda, not both")
            re = t.pop("re_lambda")
            allowed = {"dissipation_rate", "kinematic_viscosity", "integral_time"}
            extra = sorted(set(t) - allowed)
            if extra:
                raise ValueError(f"unknown parameter(s) for Turbulence: {', '.join(extra)}")
            if "dissipation_rate" not in t:
                raise ValueError("[turbulence]: dissipation_rate is required with re_lambda")
            t.setdefault("kinematic_viscosity", fluid.kinematic_viscosity)
            turbulence = Turbulence.from_re_lambda(re, **t)
        elif t:
            t.setdefault("kinematic_viscosity", fluid.kinematic_viscosity)
            turbulence = from_mapping(Turbulence, t)
        else:
            turbulence = Turbulence.paper()
            if fluid.kinematic_viscosity != turbulence.kinematic_viscosity:
                raise ValueError(
                    "[turbulence] is missing: the paper's turbulence (the default) needs the "
                    "paper's fluid, nu = 1e-5 m^2/s; give dissipation_rate and re_lambda or u_rms"
                )
            defaults.append(
                "turbulence = the paper's Table I (epsilon = "
                f"{turbulence.dissipation_rate:.4g} m^2/s^3, u' = {turbulence.u_rms:.3g} m/s, "
                f"T_e = {turbulence.eddy_turnover_time:.3g} s)"
            )
        sc = dict(data.get("scene", {}))
        extra = sorted(set(sc) - {"number_density"})
        if extra:
            raise ValueError(f"unknown parameter(s) in [scene]: {', '.join(extra)}")
        scene = Scene(fluid, particles, turbulence, **sc)
        if "number_density" not in sc:
            defaults.append(f"scene.number_density = {scene.number_density:.4g} 1/m^3")
        kernel = dict(data.get("kernel", {}))
        structure = {k: kernel.pop(k) for k in _STRUCTURE_KEYS if k in kernel}
        for k in _STRUCTURE_KEYS:
            if k not in structure:
                defaults.append(f"kernel.{k} = {_field_default(cls, k)}")
        run = dict(data.get("run", {}))
        valid = {f.name for f in dataclasses.fields(cls)} - {"scene", "kernel_options"}
        valid -= {*_STRUCTURE_KEYS, "defaults_used"}
        extra = sorted(set(run) - valid)
        if extra:
            raise ValueError(
                f"unknown parameter(s) in [run]: {', '.join(extra)}; valid: "
                f"{', '.join(sorted(valid))}"
            )
        if "t_end" in run:
            run["t_end"] = parse_time(run["t_end"], "t_end")
        if "snapshot_times" in run:
            snaps = run["snapshot_times"]
            if not isinstance(snaps, list):
                raise ValueError("[run] snapshot_times must be a list of times")
            run["snapshot_times"] = tuple(parse_time(x, "snapshot_times") for x in snaps)
        for k in ("sizes", "t_end"):
            if k not in run:
                defaults.append(f"run.{k} = {_field_default(cls, k)}")
        return cls(
            scene=scene,
            kernel_options=kernel,
            defaults_used=tuple(defaults),
            **structure,
            **run,
        )

    @classmethod
    def from_cli(cls, args: Any) -> DesignInputs:
        """From the ``smolagg run`` namespace: a scene file, or the paper preset with overrides
        (``--t-end`` in seconds, or with a unit: ``10s``, ``5ms``, ``20T0``)."""
        if args.scene is not None:
            if args.St is not None or args.Ad is not None:
                raise ValueError("--scene cannot be combined with --St/--Ad")
            base = cls.from_toml(args.scene)
        else:
            st = 5.8 if args.St is None else args.St
            ad = 64.0 if args.Ad is None else args.Ad
            base = cls.paper(St_k=st, Ad=ad)
        changes: dict[str, Any] = {}
        for name, attr in (
            ("method", "method"),
            ("solver", "solver"),
            ("sizes", "sizes"),
            ("theta", "theta"),
            ("mean_normal_velocity", "v_cn"),
            ("model", "model"),
            ("breakage_efficiency", "breakage_efficiency"),
            ("bond_failure_rate", "bond_failure_rate"),
        ):
            value = getattr(args, attr, None)
            if value is not None:
                changes[name] = value
        if args.t_end is not None:
            changes["t_end"] = parse_time(args.t_end, "--t-end")
            if base.snapshot_times is not None and max(base.snapshot_times) > changes["t_end"]:
                changes["snapshot_times"] = None  # spread over the new t_end
        return dataclasses.replace(base, **changes)

    @property
    def model_kernel_options(self) -> dict[str, Any]:
        """The ZWW options of the call: the model's (calibrated factors or none), then the
        given ``kernel_options``."""
        base = _calibrated_options(self.scene) if self.resolved_model == "calibrated" else {}
        return base | self.kernel_options

    def kernel(self) -> ZWWKernel:
        """The ZWW collision kernel (no Θ) of these inputs."""
        return ZWWKernel.for_scene(
            self.scene,
            self.chi,
            self.fractal_dimension,
            self.response_time_model,
            **self.model_kernel_options,
        )


def _field_default(cls: type, name: str) -> str:
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    value = f.default
    if name == "t_end":
        return f"{value:g} s"
    return f"{value!r}"


def _defaults_of(cls: type, given: dict[str, Any], table: str) -> list[str]:
    """``table.field = value unit`` for every field of ``cls`` not in ``given``."""
    from smolagg.params import units_of

    units = units_of(cls)
    out = []
    for f in dataclasses.fields(cls):
        if f.name not in given and f.default is not dataclasses.MISSING:
            unit = units.get(f.name, "")
            unit = "" if unit in ("", "-") else f" {unit}"
            out.append(f"{table}.{f.name} = {f.default:g}{unit}")
    return out


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DesignSolution:
    """The solve behind a design call, on the reported sizes 1..N whatever the solver.

    Attributes
    ----------
    t : output times [s]; n : n(t, A) [1/m³] for A = 1..N (from the pivots for the sectional
        solver: exact up to size 16, interpolated per unit size above)
    moments : M0, M1, M2 [1/m³] over the solver's whole resolved range (nt, 3)
    largest_size : the largest resolved size [primaries] (N, or the last pivot)
    effective_kernel : Γ(t)/Γ0 over the whole resolved range [-] (nt,)
    mass_defect, truncation_loss, truncation_flux, loss_time, gelation_suspected,
    second_moment_growth : as in :class:`smolagg.solvers.PBEResult` (flux NaN if not known)
    solver, method, rtol, atol, nfev, njev, nsteps, wall_time, error_estimate, error_method,
    success, message, truncation : bookkeeping
    raw : the solver's own result
    """

    t: np.ndarray
    n: np.ndarray
    moments: np.ndarray
    largest_size: float
    effective_kernel: np.ndarray
    mass_defect: np.ndarray
    truncation_loss: np.ndarray
    truncation_flux: np.ndarray
    loss_time: float | None
    second_moment_growth: float
    solver: str
    method: str
    rtol: float
    atol: float
    nfev: int
    njev: int
    nsteps: int
    wall_time: float
    error_estimate: float
    error_method: str
    success: bool
    message: str
    truncation: str
    warnings: tuple[str, ...]
    raw: Any = None

    @property
    def gelation_suspected(self) -> bool:
        """The truncation loss passed 1 % (the solvers' warning level)."""
        return self.loss_time is not None

    @property
    def M0(self) -> np.ndarray:
        return self.moments[:, 0]

    @property
    def M1(self) -> np.ndarray:
        return self.moments[:, 1]

    @property
    def M2(self) -> np.ndarray:
        return self.moments[:, 2]


@dataclass(frozen=True)
class DesignPoint:
    """The numbers of a design call without its tables and plots (:func:`design_point`, what
    a sweep point needs). :class:`DesignResult` adds the tables to the same numbers.

    Attributes
    ----------
    inputs : the :class:`DesignInputs`
    theta, regime, adhesion_normal, mean_normal_velocity : the sticking call (regime "given"
        when Θ was given)
    pbe : the :class:`DesignSolution` used
    run_time : wall time of the whole call [s]
    compile_time : the part of ``run_time`` spent compiling numba kernels [s]: non-zero only
        on a first call after an install or an edit of the package (kernels are cached on
        disk and in memory after it)
    warnings : solver messages and sense checks of the inputs
    caveats : what the headline must say about the answer (gelation, accuracy)
    solver_notes : what the call decided about the solver (growing the size range)
    model_error : the model error the validation against the DNS-DEM measured for this scene
        and configuration (:func:`smolagg.validity.model_error`), or "extrapolated" and why;
        None when Θ was given
    breakage_efficiency : β used (given, or of the ``"head-on"`` law; 0: no breakage)
    columns : the time-series columns, name -> values over the output times ``columns["t_s"]``
        (arrays; theta and regime are scalars); the columns of ``DesignResult.timeseries``
    kappa_fits : the Eq. (14) fits at the output times
        (:class:`~smolagg.distribution.KappaSeries`)
    """

    inputs: DesignInputs
    theta: float
    regime: str
    adhesion_normal: float | None
    mean_normal_velocity: float | None
    pbe: DesignSolution
    run_time: float
    compile_time: float = 0.0
    warnings: tuple[str, ...] = ()
    caveats: tuple[str, ...] = ()
    solver_notes: tuple[str, ...] = ()
    model_error: ModelErrorEstimate | None = None
    breakage_efficiency: float = 0.0
    columns: dict[str, Any] = field(default_factory=dict, repr=False)
    kappa_fits: Any = field(default=None, repr=False)

    def _compile_note(self) -> str:
        # a first call compiles the kernels: say so beside its run time (≥ 0.05 s)
        if self.compile_time < 0.05:
            return ""
        return f" ({self.compile_time:.1f} s of it compiling kernels on first use)"


@dataclass(frozen=True)
class DesignResult(DesignPoint):
    """Output of :func:`design_call`: the :class:`DesignPoint` numbers and their tables.

    Attributes
    ----------
    timeseries : DataFrame over time (units in :data:`TIMESERIES_COLUMNS`): t_s, t_T0 (paper
        scenes only), kappa, kappa_error (1σ), kappa_moment (:func:`kappa_from_number`), beta
        (NaN at t = 0, where κ = 0), fit_rms_log_residual, fit_points, mean_size,
        mass_mean_size, fraction_in_agglomerates, gamma_over_gamma0, theta, regime,
        mass_defect, truncation_loss, truncation_flux_per_m3_s
    distributions : tidy DataFrame at the snapshot times: t_s, (t_T0), size, n_over_n0, P and
        the exponential fit n_fit_over_n0
    (the other attributes as in :class:`DesignPoint`)
    """

    timeseries: pd.DataFrame = field(kw_only=True)
    distributions: pd.DataFrame = field(kw_only=True)

    def headline(self) -> str:
        """The answer at t_end in one paragraph for the terminal (with any caveat)."""
        last = self.timeseries.iloc[-1]
        err = self.pbe.error_estimate
        err_text = f"error estimate {err:.1e}" if math.isfinite(err) else "no error estimate"
        kappa_text = (
            f"kappa = {last.kappa:.3f}"
            if math.isfinite(last.kappa)
            else "kappa not fitted (no size above the fit's cut)"
        )
        text = (
            f"St_k = {self.inputs.scene.stokes:.3g}, Ad = {self.inputs.scene.adhesion:.3g}, "
            f"Theta = {self.theta:.3g} ({self.regime}); at t = {format_time(last.t_s)}: "
            f"{kappa_text}, {100 * last.fraction_in_agglomerates:.1f} % of "
            f"primaries in agglomerates, Gamma/Gamma0 = {last.gamma_over_gamma0:.3g}; "
            f"solver {self.pbe.solver}, run time {self.run_time:.2f} s{self._compile_note()}, "
            f"{err_text}, mass "
            f"defect {np.nanmax(np.abs(self.pbe.mass_defect)):.1e}"
        )
        if self.model_error is not None:
            text += f"\n  model error: {self.model_error.describe()}"
        for c in self.caveats:
            text += f"\n  CAVEAT: {c}"
        return text

    def write(
        self, out: str | Path, table_format: str = "csv", plots: bool = True
    ) -> dict[str, Path]:
        """Write the time series, distributions, column units (``columns.json``), plots and the
        Markdown summary into the folder ``out``. The folder is written aside and swapped in
        whole, under a lock: two runs into one folder never leave a mixed set of files."""
        import json

        from smolagg.io import atomic_folder, write_table, write_text

        choice("table_format", table_format, ("csv", "parquet"))
        final = Path(out)
        with atomic_folder(final) as d:
            paths = {
                "timeseries": write_table(self.timeseries, d / f"timeseries.{table_format}"),
                "distributions": write_table(
                    self.distributions, d / f"distributions.{table_format}"
                ),
            }
            meta = {
                "timeseries": {c: TIMESERIES_COLUMNS[c] for c in self.timeseries.columns},
                "distributions": {c: DISTRIBUTION_COLUMNS[c] for c in self.distributions},
                "solver": self.pbe.solver,
                "caveats": list(self.caveats),
                "defaults_used": list(self.inputs.defaults_used),
            }
            paths["columns"] = write_text(
                json.dumps(meta, indent=2, ensure_ascii=False), d / "columns.json"
            )
            if plots:
                for name, fig in (
                    ("plot_distributions", plot_distributions(self)),
                    ("plot_kappa", plot_kappa(self)),
                ):
                    paths[name] = d / f"{name.removeprefix('plot_')}.png"
                    fig.savefig(paths[name], dpi=120)
            paths["summary"] = write_text(summary_markdown(self, paths), d / "summary.md")
        return {k: final / p.name for k, p in paths.items()}


#: Unit and meaning of every time-series column (written to ``columns.json``).
TIMESERIES_COLUMNS: dict[str, dict[str, str]] = {
    "t_s": {"unit": "s", "description": "time"},
    "t_T0": {"unit": "T0 = 0.1 ms", "description": "time in the paper's unit (paper scenes)"},
    "kappa": {"unit": "-", "description": "kappa of Eq. (14), least-squares fit (n/n0 >= 0.3 %)"},
    "kappa_error": {"unit": "-", "description": "1 sigma of kappa"},
    "kappa_moment": {"unit": "-", "description": "kappa with the same M0 as the solution"},
    "beta": {"unit": "-", "description": "beta(kappa) of Eq. (14); empty at t = 0 (kappa = 0)"},
    "fit_rms_log_residual": {"unit": "-", "description": "rms of ln(n/n0) residuals of the fit"},
    "fit_points": {"unit": "-", "description": "sizes used in the fit"},
    "mean_size": {"unit": "primaries", "description": "M1/M0 over the resolved sizes"},
    "mass_mean_size": {"unit": "primaries", "description": "M2/M1 over the resolved sizes"},
    "fraction_in_agglomerates": {"unit": "-", "description": "1 - n(1)/n0"},
    "gamma_over_gamma0": {"unit": "-", "description": "effective collision kernel Gamma(t)/Gamma0"},
    "theta": {"unit": "-", "description": "sticking probability"},
    "regime": {"unit": "", "description": "regime of Eq. (21), or 'given'"},
    "mass_defect": {"unit": "-", "description": "1 - (M1 + primaries past the range)/n0"},
    "truncation_loss": {"unit": "-", "description": "primaries past the largest size / n0"},
    "truncation_flux_per_m3_s": {
        "unit": "1/(m^3 s)",
        "description": "rate at which primaries pass the largest size (empty if not known)",
    },
}
DISTRIBUTION_COLUMNS: dict[str, dict[str, str]] = {
    "t_s": {"unit": "s", "description": "snapshot time"},
    "t_T0": {"unit": "T0 = 0.1 ms", "description": "snapshot time in the paper's unit"},
    "size": {"unit": "primaries", "description": "agglomerate size A"},
    "n_over_n0": {"unit": "-", "description": "n(A)/n0"},
    "P": {"unit": "-", "description": "A n(A)/n0, fraction of primaries in size A"},
    "n_fit_over_n0": {"unit": "-", "description": "Eq. (14) with the fitted kappa"},
}


def format_time(t: float) -> str:
    """A time [s] for people: ``10 s``, ``2 ms``, ``0.25 µs``."""
    t = float(t)
    if t == 0 or t >= 1.0:
        return f"{t:.4g} s"
    if t >= 1e-3:
        return f"{t * 1e3:.4g} ms"
    return f"{t * 1e6:.4g} µs"


# --------------------------------------------------------------------------------------------
def effective_kernel_ratio(kernel_matrix: np.ndarray, n: np.ndarray, n0: float, g0: float):
    """Γ(t)/Γ0 = Σ_ij Γ(i, j) n_i n_j/(n0² Γ0) [-] for rows n (nt, N) (module docstring)."""
    return np.einsum("ti,ij,tj->t", n, kernel_matrix, n) / (n0**2 * g0)


def _is_paper_scene(scene: Scene) -> bool:
    return (
        scene.particles.radius == PAPER_UNITS.particle_radius
        and scene.turbulence == _paper_turbulence()
    )


@functools.lru_cache(maxsize=1)
def _paper_turbulence() -> Turbulence:
    return Turbulence.paper()


class _NoProgress:
    """Stands in for the tqdm bar when no progress is shown (a disabled bar costs ~0.1 ms)."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(enabled: bool, total: int):
    if not enabled:
        return _NoProgress()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="design call", unit="stage", leave=False)


def design_point(inputs: DesignInputs | None = None, *, progress: bool = False) -> DesignPoint:
    """The lean design call: the solve and the time-series numbers of :func:`design_call`
    (same code, same numbers) without its tables, distributions and warnings; the caveats
    are returned, not issued. ``progress`` shows the stages as a tqdm bar."""
    inputs = _checked(inputs)
    bar = _progress(progress, 6)
    with compile_clock() as clock:
        point = _design_point(inputs, bar)
    bar.update(1)
    bar.close()
    return dataclasses.replace(point, compile_time=clock.seconds)


def _checked(inputs: DesignInputs | None) -> DesignInputs:
    inputs = DesignInputs() if inputs is None else inputs
    if not isinstance(inputs, DesignInputs):
        raise ValueError("inputs must be a DesignInputs")
    return inputs


def _design_point(inputs: DesignInputs, bar) -> DesignPoint:
    from smolagg.distribution import fit_kappa_series
    from smolagg.sticking import (
        adhesion_normal,
        mean_normal_collision_velocity,
        sticking_probability,
    )

    start = time.perf_counter()
    scene = inputs.scene
    notes = list(plausibility(scene))
    for note in notes:
        log.warning("input check: %s", note)
    kernel = inputs.kernel()
    if inputs.theta is None and inputs.resolved_model == "calibrated":
        theta, v, ad_n = _head_on_theta(inputs)
        regime = "head-on"
    elif inputs.theta is None:
        v = inputs.mean_normal_velocity
        v = mean_normal_collision_velocity(scene, **inputs.kernel_options) if v is None else v
        ad_n = float(adhesion_normal(scene, v))
        st = sticking_probability(ad_n)
        theta, regime = float(st.theta), str(st.regime)
    else:
        v, ad_n = inputs.mean_normal_velocity, None
        theta, regime = float(inputs.theta), "given"
    n0 = scene.number_density
    g0 = scene.saffman_turner_kernel
    times = inputs.output_times
    efficiency, breakage_note = _breakage_efficiency(inputs, v)
    solve_inputs = inputs
    if inputs.breakage_efficiency is None or isinstance(inputs.breakage_efficiency, str):
        solve_inputs = dataclasses.replace(inputs, breakage_efficiency=efficiency)
    bar.update(1)
    bar.set_postfix_str("solving")
    if theta == 0.0:
        sol = _no_collisions(inputs, times, kernel, n0, g0)
        solver_notes: list[str] = ["Θ = 0: no agglomeration, nothing to solve"]
    else:
        optional = inputs.breakage_efficiency is None
        sol, solver_notes = _solve(solve_inputs, kernel, theta, n0, g0, times, bar, optional)
        if sol.solver != "discrete":  # the grown or large-N solve has no breakage
            efficiency = 0.0
    if breakage_note:
        solver_notes = [breakage_note, *solver_notes]
    bar.set_postfix_str("fits")
    n = sol.n
    fits = fit_kappa_series(sol.t, n, n0)
    beta = np.where(fits.kappa > 0, fits.beta, np.nan)  # κ = 0 (t = 0): β is infinite
    cols: dict[str, Any] = {"t_s": sol.t}
    if _is_paper_scene(scene):
        cols["t_T0"] = _clean_times(sol.t / PAPER_UNITS.time)
    with np.errstate(invalid="ignore", divide="ignore"):
        cols.update(
            {
                "kappa": fits.kappa,
                "kappa_error": fits.kappa_std,
                "kappa_moment": kappa_from_number(sol.M0 / n0),
                "beta": beta,
                "fit_rms_log_residual": fits.rms_log_residual,
                "fit_points": fits.n_points,
                "mean_size": sol.M1 / np.where(sol.M0 > 0, sol.M0, np.nan),
                "mass_mean_size": sol.M2 / np.where(sol.M1 > 0, sol.M1, np.nan),
                "fraction_in_agglomerates": 1.0 - n[:, 0] / n0 + 0.0,  # no -0.0
                "gamma_over_gamma0": sol.effective_kernel,
                "theta": theta,
                "regime": regime,
                "mass_defect": sol.mass_defect + 0.0,
                "truncation_loss": sol.truncation_loss,
                "truncation_flux_per_m3_s": sol.truncation_flux,
            }
        )
    return DesignPoint(
        inputs=inputs,
        columns=cols,
        kappa_fits=fits,
        theta=theta,
        regime=regime,
        adhesion_normal=ad_n,
        mean_normal_velocity=v,
        pbe=sol,
        run_time=time.perf_counter() - start,
        warnings=tuple(dict.fromkeys([*notes, *sol.warnings])),
        caveats=_caveats(inputs, sol, fits.kappa),
        solver_notes=tuple(solver_notes),
        model_error=_model_error(inputs, ad_n, efficiency),
        breakage_efficiency=efficiency,
    )


def _breakage_efficiency(inputs: DesignInputs, v_cn: float | None) -> tuple[float, str]:
    """β of the call and a note on the model's choice: the given number; the head-on law
    (:mod:`smolagg.breakage`) when asked for; for ``None`` the model's (the law for the
    calibrated model where it passes :data:`NEGLIGIBLE_BREAKAGE` and the call is discrete,
    else 0)."""
    b = inputs.breakage_efficiency
    if b is None:
        if inputs.resolved_model != "calibrated" or inputs.bond_failure_rate > 0:
            return 0.0, ""
        beta = _head_on_breakage(inputs, v_cn)
        if beta < NEGLIGIBLE_BREAKAGE:
            return 0.0, ""
        if not inputs.discrete_call:
            return 0.0, (
                f"the calibrated model's breakage (β = {beta:.3g}) is left out: only the discrete "
                f"solver has it (sizes <= {DENSE_SIZE_LIMIT}, truncation 'drop')"
            )
        return beta, ""
    if not isinstance(b, str):
        return float(b), ""
    return _head_on_breakage(inputs, v_cn), ""


def _head_on_breakage(inputs: DesignInputs, v_cn: float | None) -> float:
    """β of the head-on law at the call's ⟨v_cn⟩
    (:func:`smolagg.breakage.scene_breakage_efficiency`)."""
    from smolagg.breakage import scene_breakage_efficiency

    return scene_breakage_efficiency(inputs.scene, v_cn)


def _head_on_theta(inputs: DesignInputs) -> tuple[float, float, float]:
    """Θ, ⟨v_cn⟩ [m/s] and Ad_n of the calibrated model
    (:func:`smolagg.sticking_headon.calibrated_head_on_theta`) at the calibrated (or given)
    ⟨v_cn⟩."""
    from smolagg.calibration import load_kernel_calibration
    from smolagg.sticking_headon import calibrated_head_on_theta

    scene = inputs.scene
    v = inputs.mean_normal_velocity
    v = load_kernel_calibration().mean_normal_velocity(scene) if v is None else v
    theta = calibrated_head_on_theta(scene, v)
    return theta, float(v), float(scene.adhesion_normal(v))


def design_call(inputs: DesignInputs | None = None, *, progress: bool = False) -> DesignResult:
    """Predict the agglomerate evolution for ``inputs`` (default: the paper scene).

    ``progress`` shows a tqdm bar over the stages (kernel, solve, error estimate, a grown
    size range, κ fits). Solver warnings are gathered into the result (``warnings``,
    ``caveats``); one :class:`~smolagg.pbe.GelationWarning` is issued when the answer carries
    a gelation caveat. The numbers come from :func:`design_point`, which a sweep calls alone.
    """
    from smolagg.distribution import exponential_distribution
    from smolagg.pbe import GelationWarning

    start = time.perf_counter()
    inputs = _checked(inputs)
    bar = _progress(progress, 6)
    with compile_clock() as clock:
        point = _design_point(inputs, bar)
    inputs, sol, n0 = point.inputs, point.pbe, point.inputs.scene.number_density
    cols, kappa = point.columns, point.kappa_fits.kappa
    ts = pd.DataFrame(cols)
    rows = []
    sizes = np.arange(1, inputs.sizes + 1)
    for t_snap in inputs.output_snapshots:
        k = int(np.argmin(np.abs(sol.t - t_snap)))
        fit = (
            exponential_distribution(sizes, kappa[k])
            if kappa[k] > 0
            else np.full(sizes.size, np.nan)
        )
        row = {"t_s": sol.t[k]}
        if "t_T0" in cols:
            row["t_T0"] = cols["t_T0"][k]
        row.update(
            {
                "size": sizes,
                "n_over_n0": sol.n[k] / n0,
                "P": sizes * sol.n[k] / n0,
                "n_fit_over_n0": fit,
            }
        )
        rows.append(pd.DataFrame(row))
    dist = pd.concat(rows, ignore_index=True)
    bar.update(1)
    bar.close()
    numbers = {f.name: getattr(point, f.name) for f in dataclasses.fields(point)}
    numbers["run_time"] = time.perf_counter() - start
    numbers["compile_time"] = clock.seconds
    result = DesignResult(**numbers, timeseries=ts, distributions=dist)
    for c in point.caveats:
        if c.startswith(("gelation", "truncation")):
            warnings.warn(c, GelationWarning, stacklevel=2)
    return result


def _model_error(
    inputs: DesignInputs, ad_n: float | None, beta: float = 0.0
) -> ModelErrorEstimate | None:
    """The validated model error for the call's configuration (None when Θ was given, breakage
    was set by hand, or the configuration was not validated: the calibrated model on a given
    ⟨v_cn⟩)."""
    if inputs.theta is not None or ad_n is None or inputs.breakage:
        return None
    calibrated = _calibrated_options(inputs.scene)
    opts = {k: v for k, v in inputs.model_kernel_options.items() if k in calibrated}
    kernel = "calibrated" if opts and opts == calibrated else "a-priori"
    if inputs.resolved_model == "calibrated":
        if inputs.mean_normal_velocity is not None:
            return None
        source = "headon-gamma+breakage" if beta > 0 else "headon-gamma"
    else:
        source = "eq21-apriori" if inputs.mean_normal_velocity is None else "eq21-measured"
    return model_error(inputs.scene, inputs.t_end, ad_n, kernel=kernel, theta_source=source)


def _calibrated_options(scene: Scene) -> dict[str, float]:
    """The shipped kernel calibration's ZWW options at the scene's St_k ({} outside its
    range)."""
    from smolagg.calibration import load_kernel_calibration

    try:
        return load_kernel_calibration().options_for(scene)
    except ValueError:
        return {}


def _caveats(inputs: DesignInputs, sol: DesignSolution, kappa: np.ndarray) -> tuple[str, ...]:
    out = []
    loss = float(sol.truncation_loss[-1])
    if loss > inputs.loss_tolerance:
        lt = "" if sol.loss_time is None else f" at t = {format_time(sol.loss_time)}"
        head = (
            f"the truncation loss passed 1 %{lt} and is {100 * loss:.1f} % at t_end with sizes "
            f"up to {sol.largest_size:.3g} primaries (tolerance {100 * inputs.loss_tolerance:g} %)"
        )
        if sol.largest_size >= GROWN_SIZE_RANGE:
            out.append(
                f"gelation: {head}; those primaries are in agglomerates larger than any resolved "
                "size (the kernel gels), so the fraction in agglomerates is a lower bound and "
                "the sizes and kappa describe the finite agglomerates only"
            )
        else:
            out.append(
                f"truncation: {head}: N is too small or the kernel gels; solver='auto' grows "
                "the size range"
            )
    if not sol.success:
        out.append(f"the integrator stopped early ({sol.message}): later rows are NaN")
    defect = float(np.nanmax(np.abs(sol.mass_defect)))
    if not defect < 1e-6:
        out.append(f"mass defect {defect:.1e} exceeds 1e-6: tighten rtol/atol")
    err = sol.error_estimate
    if math.isfinite(err) and err > 1e-4:
        out.append(f"integration error estimate {err:.1e} exceeds 1e-4: tighten rtol/atol")
    if np.isnan(kappa[1:]).any():
        out.append("kappa could not be fitted at some times (no size above the 0.3 % cut)")
    return tuple(out)


def _gathered(fn, *args, **kwargs):
    """Call a solver, gathering its warnings (returned as messages) instead of raising them."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kwargs)
    return out, [str(w.message) for w in caught]


def _solve(
    inputs, kernel, theta, n0, g0, times, bar, optional_breakage: bool = False
) -> tuple[DesignSolution, list[str]]:
    """Run the chosen solver; grow the size range when the truncation loss passes the
    tolerance (``auto``), without the breakage if it is the model's (``optional_breakage``),
    not at all if it was asked for."""
    choice_ = inputs.solver
    notes: list[str] = []
    if choice_ == "auto":
        choice_ = "discrete" if inputs.sizes <= DENSE_SIZE_LIMIT else "fast"
        if choice_ == "fast":
            notes.append(
                f"N = {inputs.sizes} > {DENSE_SIZE_LIMIT}: the low-rank large-N solver is used"
            )
    keeps_breakage = inputs.breakage and not optional_breakage
    grow = inputs.solver == "auto" and inputs.truncation == "drop" and not keeps_breakage
    # the long solves (sectional, low-rank) show their own bar over the simulated time
    show = not isinstance(bar, _NoProgress)
    sol = _SOLVE[choice_](inputs, kernel, theta, n0, g0, times, progress=show)
    bar.update(2)
    loss = float(sol.truncation_loss[-1])
    if keeps_breakage and loss > inputs.loss_tolerance:
        notes.append(
            f"truncation loss {100 * loss:.1f} % at t_end: the size range is not grown because "
            "breakage is solved by the discrete solver only; raise sizes"
        )
    if grow and loss > inputs.loss_tolerance:
        if inputs.breakage:
            notes.append(
                f"the calibrated model's breakage (β = {inputs.breakage_efficiency:.3g}) is left "
                "out of the grown size range: the sectional solver does not have it"
            )
        bar.set_postfix_str("growing the size range")
        grown = _solve_sectional(inputs, kernel, theta, n0, g0, times, progress=show)
        f_before = 1.0 - sol.n[-1, 0] / n0
        f_after = 1.0 - grown.n[-1, 0] / n0
        msg = (
            f"truncation loss {100 * loss:.1f} % at t_end with sizes up to "
            f"{sol.largest_size:.3g} > tolerance {100 * inputs.loss_tolerance:g} %: re-solved "
            f"with sizes up to {grown.largest_size:.3g} primaries (sectional solver); loss now "
            f"{100 * float(grown.truncation_loss[-1]):.1f} %, fraction in agglomerates at t_end "
            f"{100 * f_before:.2f} % before and {100 * f_after:.2f} % now"
        )
        if grown.loss_time is not None and sol.loss_time is not None:
            msg += (
                f"; the loss passed 1 % at t = {format_time(sol.loss_time)} before and at "
                f"t = {format_time(grown.loss_time)} now"
            )
        notes.append(msg)
        log.info(msg)
        sol = grown
    bar.update(2)
    return sol, notes


def _discrete_matrix(kernel, size_count: int) -> np.ndarray:
    """Γ(i, j) on 1..N [m³/s], read-only. Kept for the last few kernels up to
    :data:`CACHED_MATRIX_SIZES`: the kernel does not involve γ, n0 or Θ, so a sweep over
    those builds it once."""
    if size_count <= CACHED_MATRIX_SIZES:
        try:
            return _cached_matrix(kernel, size_count)
        except TypeError:  # a kernel with unhashable options
            pass
    return kernel.matrix(size_count)


@functools.lru_cache(maxsize=8)
def _cached_matrix(kernel, size_count: int) -> np.ndarray:
    m = kernel.matrix(size_count)
    m.setflags(write=False)
    return m


def _solve_discrete(inputs, kernel, theta, n0, g0, times, progress=False) -> DesignSolution:
    # ``progress`` is not passed on: a dense solve up to the dense size limit takes milliseconds
    from smolagg.solvers import solve_pbe

    gamma = _discrete_matrix(kernel, inputs.sizes)
    breakage = None
    if inputs.breakage:
        breakage = Breakage(
            collision_breakage_matrix(gamma, inputs.breakage_efficiency),
            inputs.bond_failure_rate,
        )
    pbe, msgs = _gathered(
        solve_pbe,
        theta * gamma,
        n0,
        times,
        method=inputs.method,
        truncation=inputs.truncation,
        rtol=inputs.rtol,
        atol=inputs.atol,
        estimate_error=inputs.estimate_error,
        breakage=breakage,
    )
    return DesignSolution(
        t=pbe.t,
        n=pbe.n,
        moments=pbe.moments,
        largest_size=float(inputs.sizes),
        effective_kernel=effective_kernel_ratio(gamma, pbe.n, n0, g0),
        mass_defect=pbe.mass_defect,
        truncation_loss=pbe.truncation_loss,
        truncation_flux=pbe.truncation_flux,
        loss_time=pbe.loss_time,
        second_moment_growth=pbe.second_moment_growth,
        solver="discrete",
        method=pbe.method,
        rtol=pbe.rtol,
        atol=pbe.atol,
        nfev=pbe.nfev,
        njev=pbe.njev,
        nsteps=pbe.nsteps,
        wall_time=pbe.wall_time,
        error_estimate=pbe.error_estimate,
        error_method=pbe.error_method,
        success=pbe.success,
        message=pbe.message,
        truncation=pbe.truncation,
        warnings=tuple(msgs),
        raw=pbe,
    )


def _per_size(number: np.ndarray, pivots: np.ndarray, size_count: int) -> np.ndarray:
    """n(A) [1/m³] at A = 1..N from numbers per pivot: exact at whole-number pivots, else
    the number per unit size (cell widths between geometric means) interpolated in log-log."""
    from smolagg.sectional import cell_edges

    sizes = np.arange(1, size_count + 1, dtype=float)
    width = np.diff(cell_edges(pivots))
    whole = np.isclose(pivots, np.round(pivots)) & (pivots <= 16.5)
    width[whole] = 1.0
    dens = number / width
    out = np.empty((number.shape[0], size_count))
    lx = np.log(pivots)
    with np.errstate(divide="ignore"):
        for k, row in enumerate(dens):
            ly = np.log(np.maximum(row, 1e-300))
            out[k] = np.exp(np.interp(np.log(sizes), lx, ly, right=-np.inf))
    return out


def _solve_sectional(inputs, kernel, theta, n0, g0, times, progress=False) -> DesignSolution:
    from smolagg.sectional import hybrid_grid, solve_sectional

    top = max(GROWN_SIZE_RANGE, 4.0 * inputs.sizes)
    pivots = hybrid_grid(top, GROWN_RATIO, 16)

    def gamma_a(u, w):
        return theta * kernel(u, w)

    import inspect

    # the fixed-pivot scheme: on this grid its integration is smooth through gelation (the
    # cell-average scheme needed rtol 1e-10 for a 1e-4 error estimate on a gelling scene)
    extra = (
        {"scheme": "fixed-pivot"}
        if "scheme" in inspect.signature(solve_sectional).parameters
        else {}
    )

    def run(rtol, atol):
        return _gathered(
            solve_sectional,
            gamma_a,
            pivots,
            times,
            n0=n0,
            method=inputs.method,
            rtol=rtol,
            atol=atol,
            progress=progress,
            **extra,
        )

    res, msgs = run(inputs.rtol, inputs.atol)
    x = np.asarray(res.pivots, dtype=float)
    number = np.asarray(res.number, dtype=float)
    err, err_method = math.nan, "not requested (estimate_error=False)"
    if inputs.estimate_error:
        ref, _ = run(inputs.rtol / 10, inputs.atol / 10)
        err = float(np.nanmax(np.abs(number - np.asarray(ref.number)))) / res.n_scale
        err_method = (
            f"max |N - N_ref|/n0 vs the sectional solve at rtol={inputs.rtol / 10:g}, "
            f"atol={inputs.atol / 10:g}"
        )
    kmat = np.asarray(kernel(x[:, None], x[None, :]), dtype=float)
    m2 = res.moments[:, 2]
    return DesignSolution(
        t=res.t,
        n=_per_size(number, x, inputs.sizes),
        moments=res.moments,
        largest_size=float(x[-1]),
        effective_kernel=effective_kernel_ratio(kmat, number, n0, g0),
        mass_defect=res.mass_defect,
        truncation_loss=res.truncation_loss,
        truncation_flux=np.asarray(getattr(res, "truncation_flux", np.full(res.t.size, np.nan))),
        loss_time=res.loss_time,
        second_moment_growth=float(np.nanmax(m2) / m2[0]),
        solver=f"sectional (hybrid grid, {x.size} pivots to {x[-1]:.3g})",
        method=res.method,
        rtol=inputs.rtol,
        atol=inputs.atol,
        nfev=res.nfev,
        njev=res.njev,
        nsteps=int(getattr(res, "nsteps", -1)),
        wall_time=res.wall_time,
        error_estimate=err,
        error_method=err_method,
        success=res.success,
        message=res.message,
        truncation="drop",
        warnings=tuple(msgs),
        raw=res,
    )


def _solve_fast(inputs, kernel, theta, n0, g0, times, progress=False) -> DesignSolution:
    from smolagg.fastpbe import solve_fast

    def gamma_a(u, w):
        return theta * kernel(u, w)

    res, msgs = _gathered(
        solve_fast,
        gamma_a,
        inputs.sizes,
        n0,
        times,
        rtol=max(inputs.rtol, 1e-10),
        progress=progress,
    )
    sizes = np.arange(1, inputs.sizes + 1, dtype=float)
    # Γ(t)/Γ0 from the low-rank factors would need them here; sum over the resolved part
    # that holds > 1e-12 of the number instead (the rest cannot change it at 1e-12)
    n = np.asarray(res.n, dtype=float)
    keep = int(np.max(np.nonzero(np.any(n > 1e-12 * n0, axis=0))[0])) + 1
    kmat = kernel.matrix(min(keep, DENSE_SIZE_LIMIT)) * theta
    eff = effective_kernel_ratio(kmat, n[:, : kmat.shape[0]], n0, g0) / theta
    m2 = res.moments[:, 2]
    return DesignSolution(
        t=res.t,
        n=n,
        moments=res.moments,
        largest_size=float(sizes[-1]),
        effective_kernel=eff,
        mass_defect=res.mass_defect,
        truncation_loss=res.truncation_loss,
        truncation_flux=np.full(res.t.size, np.nan),
        loss_time=res.loss_time,
        second_moment_growth=float(np.nanmax(m2) / m2[0]),
        solver="fast (low-rank FFT)",
        method=str(getattr(res, "integrator", "cvode")),
        rtol=max(inputs.rtol, 1e-10),
        atol=inputs.atol,
        nfev=res.nfev,
        njev=0,
        nsteps=-1,
        wall_time=res.wall_time,
        error_estimate=math.nan,
        error_method="not available for the fast solver",
        success=res.success,
        message=res.message,
        truncation="drop",
        warnings=tuple(msgs),
        raw=res,
    )


def _no_collisions(inputs, times, kernel, n0, g0) -> DesignSolution:
    nt = times.size
    n = np.zeros((nt, inputs.sizes))
    n[:, 0] = n0
    zeros = np.zeros(nt)
    g11 = float(kernel(1, 1)) / g0
    return DesignSolution(
        t=times,
        n=n,
        moments=np.tile([n0, n0, n0], (nt, 1)),
        largest_size=float(inputs.sizes),
        effective_kernel=np.full(nt, g11),
        mass_defect=zeros,
        truncation_loss=zeros,
        truncation_flux=zeros,
        loss_time=None,
        second_moment_growth=1.0,
        solver="none (Θ = 0)",
        method="none",
        rtol=inputs.rtol,
        atol=inputs.atol,
        nfev=0,
        njev=0,
        nsteps=0,
        wall_time=0.0,
        error_estimate=0.0,
        error_method="exact (no collisions stick)",
        success=True,
        message="Θ = 0",
        truncation=inputs.truncation,
        warnings=(),
    )


_SOLVE = {"discrete": _solve_discrete, "sectional": _solve_sectional, "fast": _solve_fast}


# --------------------------------------------------------------------------------------------
def _time_axis(result: DesignResult) -> tuple[float, str]:
    t_end = result.inputs.t_end
    if t_end >= 1.0:
        return 1.0, "t [s]"
    if t_end >= 1e-3:
        return 1e-3, "t [ms]"
    return 1e-6, "t [µs]"


def plot_distributions(result: DesignResult):
    """n(A)/n0 at the snapshot times with the Eq. (14) fits. Returns a matplotlib Figure
    (made without pyplot: the user's backend is never touched)."""
    from matplotlib.figure import Figure

    scale, _ = _time_axis(result)
    unit = {1.0: "s", 1e-3: "ms", 1e-6: "µs"}[scale]
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    dist = result.distributions
    for (t, group), marker in zip(dist.groupby("t_s"), "osx^dv", strict=False):
        line = ax.semilogy(
            group["size"],
            group["n_over_n0"],
            marker,
            ms=4,
            mfc="none",
            label=f"t = {t / scale:.4g} {unit}",
        )[0]
        ax.semilogy(group["size"], group["n_fit_over_n0"], "-", color=line.get_color(), lw=1)
    ax.axhline(TAIL_CUTOFF, color="0.6", lw=0.8, ls=":", label="n/n0 = 0.3 % (fit cut-off)")
    ax.set_xlabel("agglomerate size A")
    ax.set_ylabel("n(A)/n0")
    ax.set_ylim(1e-6, 1.2)
    ax.set_xlim(0, min(result.inputs.sizes, 30) + 0.5)
    ax.set_title(f"Size distributions and Eq. (14) fits, Θ = {result.theta:.3g}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_kappa(result: DesignResult):
    """κ(t) with its 1σ band, κ from M0, and Γ(t)/Γ0 against time in s/ms/µs. Returns a
    matplotlib Figure (no pyplot, no backend change)."""
    from matplotlib.figure import Figure

    scale, label = _time_axis(result)
    ts = result.timeseries
    t = ts.t_s / scale
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    ax.plot(t, ts.kappa, "-", label="κ, Eq. (14) fit (n/n0 ≥ 0.3 %)")
    ax.fill_between(t, ts.kappa - ts.kappa_error, ts.kappa + ts.kappa_error, alpha=0.3)
    ax.plot(t, ts.kappa_moment, ":", color="C0", label="κ from M0 (same number)")
    ax.set_xlabel(label)
    ax.set_ylabel("κ")
    ax2 = ax.twinx()
    ax2.plot(t, ts.gamma_over_gamma0, "--", color="C1", label="Γ(t)/Γ0")
    ax2.set_ylabel("Γ(t)/Γ0", color="C1")
    ax.set_title("Scale parameter κ(t) and effective collision kernel")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def summary_markdown(result: DesignResult, paths: dict[str, Path] | None = None) -> str:
    """A short Markdown report of a design call (times in seconds)."""
    inp, sc, pbe = result.inputs, result.inputs.scene, result.pbe
    t = sc.turbulence
    lines = [
        "# smolagg design call",
        "",
        f"Scene: r_p = {sc.particles.radius * 1e6:.3g} µm, ρ_p = {sc.particles.density:.4g} "
        f"kg/m³, γ = {sc.particles.surface_energy:.4g} J/m², n0 = {sc.number_density:.4g} m⁻³ "
        f"(φ = {sc.volume_fraction:.3g}); ε = {t.dissipation_rate:.4g} m²/s³, "
        f"ν = {t.kinematic_viscosity:.3g} m²/s, u′ = {t.u_rms:.3g} m/s, "
        f"Re_λ = {t.re_lambda:.3g}, η = {t.kolmogorov_length * 1e6:.3g} µm.",
        f"St_k = {sc.stokes:.3g}, Ad = {sc.adhesion:.3g}, Γ0 = {sc.saffman_turner_kernel:.4g} "
        f"m³/s, monomer collision time 1/(n0Γ0) = {format_time(sc.collision_time)}.",
    ]
    if result.caveats:
        lines += ["", "## Caveats", ""]
        lines += [f"- **{c}**" for c in result.caveats]
    if inp.defaults_used:
        lines += ["", "## Defaults used (not in the scene file)", ""]
        lines += [f"- {d}" for d in inp.defaults_used]
    lines += ["", "## Sticking and kernel", ""]
    if result.regime == "given":
        lines.append(f"Θ = {result.theta:.4g} (given).")
    elif result.regime == "head-on":
        src = "measured" if inp.mean_normal_velocity is not None else "calibrated"
        lines.append(
            f"Model `calibrated` (the DNS-DEM calibration at St_k = {sc.stokes:.3g}): "
            f"⟨v_cn⟩ = {result.mean_normal_velocity:.4g} m/s ({src}), Ad_n = "
            f"{result.adhesion_normal:.4g} → Θ = {result.theta:.4g}, the share of impacts slower "
            "than the head-on critical velocity (Eq. 18) under the generalised gamma law of "
            "impact speeds."
        )
    else:
        src = (
            "measured" if inp.mean_normal_velocity is not None else "a-priori (ZWW velocity model)"
        )
        lines.append(
            "Model `paper` (the seed paper's a-priori model): "
            f"⟨v_cn⟩ = {result.mean_normal_velocity:.4g} m/s ({src}), Ad_n = "
            f"{result.adhesion_normal:.4g} → Θ = {result.theta:.4g}, regime: {result.regime} "
            "(Eq. 21)."
        )
    if result.breakage_efficiency > 0 or inp.bond_failure_rate > 0:
        law = inp.breakage_efficiency is None or isinstance(inp.breakage_efficiency, str)
        lines.append(
            f"Breakage of agglomerates: a hit breaks a bond with probability β = "
            f"{result.breakage_efficiency:.3g}"
            + (" (the head-on law of `smolagg.breakage`)" if law else "")
            + f", a bond fails spontaneously at S = {inp.bond_failure_rate:.3g} 1/s (binary, "
            "uniform fragments; `docs/pbe.md`)."
        )
    k = inp.kernel()
    g11 = k.options.g11_model
    paper = "t_T0" in result.timeseries
    lines += [
        f"ZWW kernel (Eq. 15) with R = R_g(i) + R_g(j), χ = {inp.chi}, D_f = "
        f"{inp.fractal_dimension} (Eq. 13), response time `{inp.response_time_model}`, "
        f"F_A = {k.options.accel_factor}, g11 `{g11}`, g12 `{k.options.g12_mode}`, factor "
        f"{k.options.kernel_scale:.4g} on Γ, collision spheres "
        f"{k.options.collision_radius_factor:.4g} R_g; "
        f"Γ(1,1)/Γ0 = {float(k(1, 1)) / sc.saffman_turner_kernel:.3g}.",
        "",
        "## Model error (validation against the DNS-DEM)",
        "",
        _model_error_text(result),
        "",
        "## Results",
        "",
        "| t [s] |"
        + (" t [T0] |" if paper else "")
        + " κ | mean size | in agglomerates | Γ(t)/Γ0 | truncation loss |",
        "|---|" + ("---|" if paper else "") + "---|---|---|---|---|",
    ]
    ts = result.timeseries
    for t_snap in inp.output_snapshots:
        r = ts.iloc[int(np.argmin(np.abs(ts.t_s - t_snap)))]
        t0col = f" {r.t_T0:.4g} |" if paper else ""
        lines.append(
            f"| {r.t_s:.4g} |{t0col} {_kappa_cell(r.kappa, r.kappa_error)} | "
            f"{r.mean_size:.3f} | {100 * r.fraction_in_agglomerates:.1f} % | "
            f"{r.gamma_over_gamma0:.3g} | {r.truncation_loss:.1e} |"
        )
    lines += [
        "",
        "## Accuracy and cost",
        "",
        f"Solver {pbe.solver}, integrator `{pbe.method}` (rtol {pbe.rtol:g}, atol "
        f"{pbe.atol:g}), sizes up to {pbe.largest_size:.3g}, truncation `{pbe.truncation}`: "
        f"{_steps(pbe.nsteps)}, {pbe.nfev} RHS and {pbe.njev} Jacobian evaluations, "
        f"integrator wall time {pbe.wall_time:.3g} s; whole call {result.run_time:.3g} s"
        f"{result._compile_note()}.",
        f"Error estimate: {pbe.error_estimate:.2e} ({pbe.error_method}); "
        f"max |mass defect| {np.nanmax(np.abs(pbe.mass_defect)):.1e}; final truncation loss "
        f"{pbe.truncation_loss[-1]:.2e} of the primaries (tolerance {inp.loss_tolerance:g}).",
    ]
    for note in result.solver_notes:
        lines.append(f"Solver choice: {note}.")
    if pbe.gelation_suspected:
        lines.append(
            f"**Warning:** truncation loss passed 1 % at t = {format_time(pbe.loss_time)} "
            f"(M2 grew up to {pbe.second_moment_growth:.3g}×): the kernel gels and sizes up to "
            f"{pbe.largest_size:.3g} hide a growing mass flux; results after that time are "
            "truncation-dependent."
        )
    for w in result.warnings:
        if "passed 1%" not in w and "passed 1 %" not in w:
            lines.append(f"Warning: {w}")
    if paths:
        lines += ["", "## Files", ""]
        lines += [f"- {name}: `{Path(p).name}`" for name, p in paths.items() if name != "summary"]
        lines.append("- summary: `summary.md`; column units: `columns.json`")
        if "plot_distributions" in paths:
            lines += ["", "![n(A)/n0](distributions.png)", "", "![kappa](kappa.png)"]
    return "\n".join(lines) + "\n"


def _kappa_cell(kappa: float, error: float) -> str:
    """κ ± its fit error for the summary table; "not fitted" where there is no κ."""
    if not math.isfinite(kappa):
        return "not fitted"
    return f"{kappa:.3f} ± {error:.3f}" if math.isfinite(error) else f"{kappa:.3f}"


def _model_error_text(result) -> str:
    if result.model_error is not None:
        return result.model_error.describe()
    if result.inputs.breakage:
        return (
            "not shipped for a breakage set by hand: the shipped errors are those of the models "
            "(with the DNS-DEM's own β and S the validation's κ errors are in docs/validation.md, "
            "Breakage)."
        )
    return "Θ given: none."


def _steps(n: int) -> str:
    return f"{n} steps" if n >= 0 else "steps not reported"
