"""Spin-up to the statistically stationary state, once, cached for every later run.

Seed §II.A.1: 5000 fluid steps (Δt_F = 0.005, t = 25 ≈ 3.4 T_e) before particles are added.
:func:`spinup` runs those steps, then ``average_steps`` more while sampling the Table I
statistics (time averages and fluctuations over ≥ 2 T_e), and stores the final field as a
checkpoint in the cache folder. The file name carries a key of everything that determines the
field: grid, ν, Δt, scheme, dealiasing, forcing, seed, initial spectrum, step counts and the
code version. :func:`stationary_field` returns the cached field (computing it if asked).

Long runs show a tqdm progress bar (Re_λ, ETA), write a resumable checkpoint every
``checkpoint_seconds`` (atomic write-then-rename) and continue from it with ``resume=True``;
the result is bit-identical to an uninterrupted run with the same thread count and FFTW
wisdom (see :mod:`dnsdem.fft`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from dnsdem import __version__
from dnsdem.fft import default_cache_dir
from dnsdem.io import (
    Checkpoint,
    check_folder,
    checkpoint_bytes,
    load_checkpoint,
    restore_solver,
    save_checkpoint,
)
from dnsdem.navier_stokes import FluidConfig
from dnsdem.statistics import (
    STAT_FIELDS,
    TABLE_I,
    FlowStatistics,
    TimeAverage,
    as_row,
    flow_statistics,
)
from dnsdem.timestepping import FluidSolver

log = logging.getLogger(__name__)

#: Bump when a change of the numerics changes the spun-up field (part of the cache key).
CODE_VERSION = f"{__version__}+fluid1"


@dataclass(frozen=True)
class SpinupSettings:
    """Step counts of a spin-up.

    Parameters
    ----------
    steps : int
        Spin-up steps before averaging (paper: 5000).
    average_steps : int
        Further steps over which the statistics are averaged (3000 × 0.005 = 15 ≈ 2 T_e).
    sample_every : int
        Steps between statistics samples in the averaging window.
    """

    steps: int = 5000
    average_steps: int = 3000
    sample_every: int = 20

    def __post_init__(self) -> None:
        for name in ("steps", "average_steps", "sample_every"):
            v = getattr(self, name)
            lo = 1 if name == "sample_every" else 0
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
        if self.total_steps < 1:
            raise ValueError("steps + average_steps must be >= 1: the spin-up would run no step")

    @property
    def total_steps(self) -> int:
        """steps + average_steps."""
        return self.steps + self.average_steps


def cache_key(config: FluidConfig, settings: SpinupSettings) -> str:
    """Hex digest identifying the spun-up field of (config, settings, code version)."""
    payload = json.dumps(
        {"config": config.as_dict(), "settings": asdict(settings), "code": CODE_VERSION},
        sort_keys=True,
    )
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def cache_path(
    config: FluidConfig, settings: SpinupSettings, cache_dir: str | os.PathLike | None = None
) -> Path:
    """Path of the cached stationary field ``spinup-N<N>-<key>.h5``."""
    d = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return d / f"spinup-N{config.N}-{cache_key(config, settings)}.h5"


@dataclass(frozen=True)
class StationaryField:
    """A spun-up (or partially spun-up) fluid state and its statistics.

    Attributes
    ----------
    path : Path
        The checkpoint file.
    checkpoint : Checkpoint
        State (û, N̂^{n−1}, step, …) and the stored sample array.
    average : TimeAverage or None
        Time averages and fluctuations over the averaging window (None if no samples).
    complete : bool
        False for a partial run (stopped early).
    """

    path: Path
    checkpoint: Checkpoint
    average: TimeAverage | None
    complete: bool

    @property
    def config(self) -> FluidConfig:
        """The configuration of the run."""
        return self.checkpoint.config

    @property
    def samples(self) -> np.ndarray:
        """Statistics samples, shape (n, len(STAT_FIELDS))."""
        return self.checkpoint.arrays.get("samples", np.zeros((0, len(STAT_FIELDS))))

    def solver(self, threads: int = 1, **plan_kwargs) -> FluidSolver:
        """A :class:`FluidSolver` restored to this state, ready to ``step(f_P)``."""
        s = FluidSolver(self.config, threads=threads, **plan_kwargs)
        restore_solver(s, self.checkpoint)
        return s


def _result(path: Path, complete: bool) -> StationaryField:
    ck = load_checkpoint(path)
    samples = ck.arrays.get("samples")
    avg = TimeAverage.from_samples(samples) if samples is not None and len(samples) else None
    return StationaryField(path, ck, avg, complete)


def spinup(
    config: FluidConfig | None = None,
    settings: SpinupSettings | None = None,
    cache_dir: str | os.PathLike | None = None,
    threads: int = 1,
    resume: bool = False,
    checkpoint_seconds: float = 180.0,
    progress: bool = True,
    stop_after_steps: int | None = None,
    backend: str = "pyfftw",
    log_every: int = 250,
) -> StationaryField:
    """Run (or resume) the spin-up and averaging of ``config``; store it in the cache.

    Parameters
    ----------
    config : FluidConfig, optional
        Case (default: the paper's 128³ case).
    settings : SpinupSettings, optional
        Step counts (default 5000 + 3000).
    cache_dir : path-like, optional
        Cache folder (default ``$DNSDEM_CACHE`` or ``./.cache/dnsdem``).
    threads : int
        FFT and kernel threads.
    resume : bool
        Continue from the partial checkpoint if one exists (otherwise start afresh).
    checkpoint_seconds : float
        Wall time between partial checkpoints.
    progress : bool
        Show a tqdm progress bar on stderr.
    stop_after_steps : int, optional
        Stop after this many steps in this call (leaving a partial checkpoint); for tests and
        for splitting a run.
    backend : str
        FFT backend.
    log_every : int
        Steps between log lines (q, ε, Re_λ, CFL).

    Returns
    -------
    StationaryField
        ``complete`` is True when all steps are done and the field is in the cache.
    """
    config = config or FluidConfig()
    settings = settings or SpinupSettings()
    final = cache_path(config, settings, cache_dir)
    partial = final.with_name(final.stem + ".partial.h5")
    check_folder(final.parent, "spin-up cache folder", checkpoint_bytes(config.N))
    solver = FluidSolver(config, threads=threads, backend=backend, wisdom_dir=final.parent)
    samples: list[np.ndarray] = []
    if resume and partial.exists():
        ck = load_checkpoint(partial)
        restore_solver(solver, ck)
        samples = [row for row in ck.arrays.get("samples", np.zeros((0, len(STAT_FIELDS))))]
        log.info("resuming %s at step %d", partial, solver.step_count)
    else:
        solver.initialize_random()
    total = settings.total_steps
    stop = total if stop_after_steps is None else min(total, solver.step_count + stop_after_steps)

    def save(path):
        arr = np.array(samples) if samples else np.zeros((0, len(STAT_FIELDS)))
        save_checkpoint(path, solver, arrays={"samples": arr}, attrs=asdict(settings))

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=solver.step_count, unit="step", dynamic_ncols=True)
    t_ck = time.monotonic()
    try:
        while solver.step_count < stop:
            rec = solver.step()
            n = solver.step_count
            if n > settings.steps and (n - settings.steps) % settings.sample_every == 0:
                samples.append(as_row(flow_statistics(solver)))
            if bar is not None:
                bar.update(1)
                if n % 20 == 0:
                    bar.set_postfix(Re_lambda=f"{_re_lambda(solver):.1f}", refresh=False)
            if n % log_every == 0:
                q, _, ens = solver.energies
                log.info(
                    "step %d t=%.2f q=%.5f eps=%.5f Re_lambda=%.1f cfl=%.3f",
                    n,
                    solver.time,
                    q,
                    2 * config.nu * ens,
                    _re_lambda(solver),
                    rec.cfl,
                )
            if not math.isfinite(solver.energies[0]):
                raise FloatingPointError(f"the field blew up at step {n}")
            if time.monotonic() - t_ck > checkpoint_seconds:
                save(partial)
                t_ck = time.monotonic()
    finally:
        if bar is not None:
            bar.close()
    if solver.step_count < total:
        save(partial)
        return _result(partial, complete=False)
    save(final)
    if partial.exists():
        partial.unlink()
    return _result(final, complete=True)


def _re_lambda(solver: FluidSolver) -> float:
    q, _, ens = solver.energies
    eps = 2.0 * solver.config.nu * ens
    return q * math.sqrt(20.0 / (3.0 * solver.config.nu * eps)) if eps > 0 else math.nan


def stationary_field(
    config: FluidConfig | None = None,
    settings: SpinupSettings | None = None,
    cache_dir: str | os.PathLike | None = None,
    compute: bool = False,
    **spinup_kwargs,
) -> StationaryField:
    """The cached stationary field of ``config`` (default: the paper's 128³ case).

    Raises ``FileNotFoundError`` if it is not cached and ``compute`` is False; with
    ``compute=True`` it runs :func:`spinup` (resuming a partial run) and caches the result.
    """
    config = config or FluidConfig()
    settings = settings or SpinupSettings()
    path = cache_path(config, settings, cache_dir)
    if path.exists():
        return _result(path, complete=True)
    if not compute:
        raise FileNotFoundError(
            f"no cached spin-up at {path}; run `python -m dnsdem spinup --N {config.N}` "
            "or call stationary_field(..., compute=True)"
        )
    spinup_kwargs.setdefault("resume", True)
    return spinup(config, settings, cache_dir, **spinup_kwargs)


def reference_record(field: StationaryField) -> dict:
    """JSON-able record of a run's Table I statistics (for ``dnsdem/data``)."""
    avg = field.average
    if avg is None:
        raise ValueError("field has no statistics samples")
    return {
        "description": (
            "Time-averaged Table I statistics of dnsdem's forced isotropic turbulence "
            "(mean and standard deviation over the samples of the averaging window)."
        ),
        "code_version": CODE_VERSION,
        "config": field.config.as_dict(),
        "settings": field.checkpoint.attrs,
        "complete": field.complete,
        "n_samples": avg.n_samples,
        "t_start": avg.t_start,
        "t_end": avg.t_end,
        "mean": avg.mean,
        "std": avg.std,
        "table_i": dict(TABLE_I),
        "relative_deviation": avg.deviation_from_table_i(),
    }


__all__ = [
    "CODE_VERSION",
    "FlowStatistics",
    "SpinupSettings",
    "StationaryField",
    "cache_key",
    "cache_path",
    "reference_record",
    "spinup",
    "stationary_field",
]
