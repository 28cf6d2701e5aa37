"""The sweep file: base scene, varied parameters, sampling plan and wanted outputs.

A sweep file is TOML (SI units); unknown tables or keys are errors::

    name = "paper-uncertainty"          # optional; default: the file's stem
    [base]                               # the base design call
    preset = "paper"                     # or scene_file = "scene.toml" (relative to this file)
    St_k = 5.8                           # preset only
    Ad = 64.0                            # preset only
    [base.run]                           # scene-file tables override the preset or file
    sizes = 50
    [sample]
    method = "saltelli"                  # grid | sobol | lhs | saltelli
    n = 128                              # points (saltelli: base size N, N (D + 2) points)
    seed = 1
    [parameters]
    "particles.surface_energy" = { distribution = "loguniform", range = [0.05, 0.8] }
    "scene.number_density" = { range = [0.8e11, 3.2e11] }
    [outputs]
    quantities = ["kappa", "fraction_in_agglomerates", "mean_size", "theta"]
    times = [1.0e-3, 2.0e-3]             # s
    solver_error = true                  # also solve at 10x tighter tolerance

``method = "saltelli"`` arranges a scrambled Sobol sequence (``scipy.stats.qmc``) of
dimension 2D into Saltelli's matrices A, B and A_B^(i), as the Sobol-index estimators need;
``sobol`` and ``lhs`` are plain quasi-random samples for quantiles only.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import qmc

from smolagg.design import DesignInputs
from smolagg.sweep.parameters import Parameter, apply_parameters

METHODS = ("grid", "sobol", "lhs", "saltelli")
#: Outputs read from the design call's time series at each wanted time.
TIME_QUANTITIES = (
    "kappa",
    "kappa_error",
    "kappa_moment",
    "beta",
    "mean_size",
    "mass_mean_size",
    "fraction_in_agglomerates",
    "gamma_over_gamma0",
    "mass_defect",
    "truncation_loss",
)
#: Outputs that do not depend on time: Θ, Ad_n, ⟨v_cn⟩ [m/s], St_k, Ad, and the time [s] at
#: which the primaries lost past the largest resolved size pass 1 % (NaN if not before t_end;
#: on the size range grown to 10⁶ primaries, the time a gelling scene gels).
SCALAR_QUANTITIES = (
    "theta",
    "adhesion_normal",
    "mean_normal_velocity",
    "stokes",
    "adhesion",
    "loss_time",
)
#: Largest number of design points a sweep file may ask for.
MAX_POINTS = 10**7
#: Version of the rows' layout, part of the fingerprint: a dataset written with other
#: columns is not resumed into (2: the validated model-error columns).
ROW_FORMAT = 2


def saltelli_unit_sample(d: int, n: int, seed: int = 0) -> np.ndarray:
    """Saltelli's sample on the unit cube, (n (d + 2), d), from a scrambled Sobol sequence of
    dimension 2d whose first d columns form A and last d columns B (n a power of 2). Rows come
    in blocks of d + 2 per base row i: A_i, A_B^(1)_i, …, A_B^(d)_i, B_i, where A_B^(k) is A
    with column k taken from B."""
    if n < 1 or n & (n - 1):
        raise ValueError(f"n must be a power of 2; got {n}")
    base = qmc.Sobol(d=2 * d, scramble=True, seed=seed).random_base2(int(math.log2(n)))
    a, b = base[:, :d], base[:, d:]
    blocks = [a]
    for k in range(d):
        ab = a.copy()
        ab[:, k] = b[:, k]
        blocks.append(ab)
    blocks.append(b)
    return np.stack(blocks, axis=1).reshape(-1, d)


def output_column(quantity: str, time: float | None) -> str:
    """The dataset column of an output: ``kappa@0.002s``, or the bare name for scalars."""
    return quantity if time is None else f"{quantity}@{time:.6g}s"


@dataclass(frozen=True)
class OutputSpec:
    """The outputs of every design point.

    Parameters
    ----------
    quantities : names from ``TIME_QUANTITIES`` and ``SCALAR_QUANTITIES``
    times : output times [s] for the time-dependent quantities, increasing, in (0, t_end]
    solver_error : also report the solver's error estimate (one extra solve at 10× tighter
        tolerance)
    """

    quantities: tuple[str, ...] = ("kappa", "fraction_in_agglomerates", "mean_size", "theta")
    times: tuple[float, ...] = (2.0e-3,)
    solver_error: bool = True

    def __post_init__(self) -> None:
        q = tuple(str(x) for x in self.quantities)
        valid = TIME_QUANTITIES + SCALAR_QUANTITIES
        bad = [x for x in q if x not in valid]
        if not q or bad or len(set(q)) != len(q):
            raise ValueError(
                f"outputs.quantities must be distinct names from {', '.join(valid)}; got {q!r}"
            )
        t = tuple(float(x) for x in self.times)
        if not t or any(not (0 < x < math.inf) for x in t):
            raise ValueError("outputs.times must be a non-empty list of times in (0, inf) [s]")
        if any(b <= a for a, b in itertools.pairwise(t)):
            raise ValueError("outputs.times must be strictly increasing")
        object.__setattr__(self, "quantities", q)
        object.__setattr__(self, "times", t)

    @property
    def columns(self) -> list[str]:
        """Output column names, in dataset order."""
        cols = [output_column(q, None) for q in self.quantities if q in SCALAR_QUANTITIES]
        for t in self.times:
            cols += [output_column(q, t) for q in self.quantities if q in TIME_QUANTITIES]
        return cols


@dataclass(frozen=True)
class SweepSpec:
    """A design sweep.

    Parameters
    ----------
    base : the base :class:`~smolagg.design.DesignInputs`
    parameters : the varied parameters
    method : one of ``METHODS``
    n : sample size (``sobol``, ``lhs``: points; ``saltelli``: base size N, a power of 2)
    seed : seed of the scrambled Sobol / Latin-hypercube generator
    outputs : the :class:`OutputSpec`
    name : a label for reports
    """

    base: DesignInputs
    parameters: tuple[Parameter, ...]
    method: str = "grid"
    n: int = 0
    seed: int = 0
    outputs: OutputSpec = field(default_factory=OutputSpec)
    name: str = "sweep"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(
                f"sample.method must be one of {', '.join(METHODS)}; got {self.method!r}"
            )
        if not self.parameters:
            raise ValueError("a sweep needs at least one entry in [parameters]")
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise ValueError("each parameter may appear only once")
        if not _is_count(self.seed, 0):
            raise ValueError(f"sample.seed must be an integer >= 0; got {self.seed!r}")
        if not isinstance(self.outputs.solver_error, bool):
            raise ValueError("outputs.solver_error must be true or false")
        if self.method != "grid":
            if not _is_count(self.n, 1):
                raise ValueError(f"sample.n must be an integer >= 1; got {self.n!r}")
            if self.method == "saltelli" and (self.n < 2 or self.n & (self.n - 1)):
                raise ValueError(
                    f"sample.n must be a power of 2 >= 2 for saltelli; got {self.n} "
                    f"(try {1 << max(1, round(math.log2(max(self.n, 2))))})"
                )
            for p in self.parameters:
                p.frozen()  # every sampled parameter needs a distribution
        else:
            for p in self.parameters:
                p.grid_values()
        if self.n_points > MAX_POINTS:
            raise ValueError(f"the sweep has {self.n_points} points; at most {MAX_POINTS}")
        if self.outputs.times[-1] > self.base.t_end * (1 + 1e-12):
            raise ValueError(
                f"outputs.times must not exceed the base run's t_end = {self.base.t_end:g} s"
            )
        apply_parameters(self.design_base(), {p.name: p.typical() for p in self.parameters})

    # -- derived ------------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Parameter names, in column order."""
        return [p.name for p in self.parameters]

    @property
    def n_points(self) -> int:
        """Number of design points."""
        if self.method == "grid":
            return math.prod(p.grid_values().size for p in self.parameters)
        if self.method == "saltelli":
            return self.n * (len(self.parameters) + 2)
        return int(self.n)

    def design_base(self) -> DesignInputs:
        """The base inputs as the sweep runs them: outputs only at the wanted times."""
        return dataclasses.replace(
            self.base,
            n_times=2,
            snapshot_times=self.outputs.times,
            estimate_error=self.outputs.solver_error,
        )

    def design_matrix(self) -> pd.DataFrame:
        """One row per design point: ``point_id`` and the parameter values (SI)."""
        d = len(self.parameters)
        if self.method == "grid":
            axes = [p.grid_values() for p in self.parameters]
            values = np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, d)
        else:
            u = self.unit_sample()
            u = np.clip(u, 1e-12, 1.0 - 1e-12)  # keep unbounded inverse CDFs finite
            values = np.column_stack([p.from_unit(u[:, k]) for k, p in enumerate(self.parameters)])
        frame = pd.DataFrame(values, columns=self.names)
        frame.insert(0, "point_id", np.arange(len(frame), dtype=np.int64))
        return frame

    def unit_sample(self) -> np.ndarray:
        """The sample on the unit cube, (n_points, D); Saltelli rows ordered per base row i as
        A_i, A_B^(1)_i, …, A_B^(D)_i, B_i."""
        d = len(self.parameters)
        if self.method == "lhs":
            return qmc.LatinHypercube(d=d, seed=self.seed).random(self.n)
        if self.method == "sobol":
            m = max(0, math.ceil(math.log2(self.n)))
            return qmc.Sobol(d=d, scramble=True, seed=self.seed).random_base2(m)[: self.n]
        return saltelli_unit_sample(d, self.n, self.seed)

    def fingerprint(self) -> str:
        """A hash of everything that determines the results (resume checks it)."""
        text = json.dumps(
            {
                "base": repr(self.design_base()),
                "parameters": [repr(p) for p in self.parameters],
                "method": self.method,
                "n": self.n,
                "seed": self.seed,
                "outputs": repr(self.outputs),
                "row_format": ROW_FORMAT,
            },
            sort_keys=True,
        )
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    # -- reading ------------------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path: str | Path) -> SweepSpec:
        """Read a sweep file (see the module docstring)."""
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"sweep file not found: {p}")
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{p}: not valid TOML ({exc})") from None
        data.setdefault("name", p.stem)
        return cls.from_mapping(data, root=p.parent)

    @classmethod
    def from_mapping(cls, data: dict[str, Any], root: str | Path = ".") -> SweepSpec:
        """Build from the mapping of a sweep file; relative scene files are read from ``root``."""
        unknown = sorted(set(data) - {"name", "base", "sample", "parameters", "outputs"})
        if unknown:
            raise ValueError(f"unknown table(s) or key(s) in sweep file: {', '.join(unknown)}")
        base = _base_inputs(dict(data.get("base", {})), Path(root))
        sample = dict(data.get("sample", {}))
        extra = sorted(set(sample) - {"method", "n", "seed"})
        if extra:
            raise ValueError(f"unknown key(s) in [sample]: {', '.join(extra)}")
        params = data.get("parameters", {})
        if not isinstance(params, dict):
            raise ValueError("[parameters] must be a table")
        parameters = tuple(Parameter.from_mapping(k, v) for k, v in params.items())
        out = dict(data.get("outputs", {}))
        extra = sorted(set(out) - {"quantities", "times", "solver_error"})
        if extra:
            raise ValueError(f"unknown key(s) in [outputs]: {', '.join(extra)}")
        for key in ("quantities", "times"):
            if key in out:
                if not isinstance(out[key], list):
                    raise ValueError(f"outputs.{key} must be a list")
                out[key] = tuple(out[key])
        return cls(
            base=base,
            parameters=parameters,
            method=str(sample.get("method", "grid")),
            n=sample.get("n", 0),
            seed=sample.get("seed", 0),
            outputs=OutputSpec(**out),
            name=str(data.get("name", "sweep")),
        )


def _is_count(value: Any, low: int) -> bool:
    """Whether ``value`` is a whole number >= ``low`` (not a bool or a string)."""
    if isinstance(value, bool | str):
        return False
    try:
        return int(value) == value and value >= low
    except (TypeError, ValueError, OverflowError):
        return False


def _base_inputs(base: dict[str, Any], root: Path) -> DesignInputs:
    """The base design call of a ``[base]`` table."""
    preset = base.pop("preset", None)
    scene_file = base.pop("scene_file", None)
    preset_args = {k: base.pop(k) for k in ("St_k", "Ad") if k in base}
    tables = {"fluid", "particles", "turbulence", "scene", "kernel", "run"}
    unknown = sorted(set(base) - tables)
    if unknown:
        raise ValueError(f"unknown key(s) in [base]: {', '.join(unknown)}")
    if preset is not None and scene_file is not None:
        raise ValueError("[base]: give preset or scene_file, not both")
    if preset_args and preset is None:
        raise ValueError("[base]: St_k and Ad go with preset = 'paper'")
    if preset is None and scene_file is None:
        return DesignInputs.from_mapping(base)
    if preset is not None:
        if preset != "paper":
            raise ValueError(f"[base]: preset must be 'paper'; got {preset!r}")
        start = DesignInputs.paper(**preset_args)
    else:
        path = Path(scene_file)
        start = DesignInputs.from_toml(path if path.is_absolute() else root / path)
    overrides = {}
    for table, values in base.items():
        if not isinstance(values, dict):
            raise ValueError(f"[base.{table}] must be a table")
        overrides.update({f"{table}.{k}": v for k, v in values.items()})
    return apply_parameters(start, overrides)
