"""Command-line interface: ``smolagg run | kernel | table | sticking | infer | sweep``.

Times are seconds unless they carry a unit (``--t-end 10s``, ``5ms``, ``20T0``). Bad input
gives one line on stderr and exit code 2, never a traceback. ``-v`` shows progress bars and
the library's log (through tqdm, so log lines never break a bar).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from smolagg.cluster import scheduler_address

log = logging.getLogger("smolagg")

#: Largest N of ``smolagg kernel``: its tidy table has N(N + 1)/2 rows of 10 columns.
KERNEL_TABLE_MAX_SIZES = 3000


class _Formatter(argparse.HelpFormatter):
    """Help that lists every option's choices (argparse) and default (this formatter; an
    option whose help states its default, or that has none, is left as written)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr, exit code 2."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {' '.join(message.split())}\n")
        raise SystemExit(2)


class UsageError(ValueError):
    """A bad command line that argparse itself cannot see."""


def _number(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    return x


def _positive_float(text: str) -> float:
    x = _number(text)
    if not 0 < x < float("inf"):
        raise argparse.ArgumentTypeError(f"must be in (0, inf), got {text}")
    return x


def _nonneg_float(text: str) -> float:
    x = _number(text)
    if not 0 <= x < float("inf"):
        raise argparse.ArgumentTypeError(f"must be in [0, inf), got {text}")
    return x


def _breakage_efficiency(text: str) -> float | str:
    if text == "head-on":
        return text
    return _unit_float(text)


def _unit_float(text: str) -> float:
    x = _number(text)
    if not 0 <= x <= 1:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text}")
    return x


def _integer_at_least(low: int):
    """An argparse type: a whole number >= ``low``."""

    def integer(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if n < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {n}")
        return n

    return integer


#: argparse types of the commands: a whole number >= 1 (sizes, resamples) or >= 0 (workers).
size_type = _integer_at_least(1)
count_type = _integer_at_least(0)


def _time(text: str) -> float:
    from smolagg.units import parse_time

    try:
        return parse_time(text, "time")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_kernel_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("kernel model (ZWW options; defaults are the documented choices)")
    g.add_argument(
        "--chi",
        type=_positive_float,
        default=None,
        help="χ of Eq. (13) [-], 0.1-10 (default 1.64, or the scene file's)",
    )
    g.add_argument(
        "--Df",
        type=_positive_float,
        default=None,
        help="D_f of Eq. (13) [-], 1-3 (default 1.64, or the scene file's)",
    )
    g.add_argument("--accel-factor", type=_nonneg_float, default=None, help="F_A [-] (default 1)")
    g.add_argument(
        "--g11-model",
        default=None,
        choices=["onishi", "reade-collins", "reade-collins-relambda", "none"],
        help="monodisperse RDF fit (default onishi)",
    )
    g.add_argument(
        "--g12-mode",
        default=None,
        choices=["normalised", "raw"],
        help="g12 for identical pairs (default normalised)",
    )
    g.add_argument(
        "--response-time-model",
        default=None,
        choices=["mass-gyration", "solid-sphere", "primary"],
        help="agglomerate response time reading (default mass-gyration)",
    )


def _kernel_model(args: argparse.Namespace, base=None) -> dict:
    """chi, fractal_dimension, response_time_model and the ZWW options: the command line over
    the scene file's (``base``, a DesignInputs) over the defaults; validated."""
    from smolagg.design import DesignInputs, check_kernel_model

    base = DesignInputs() if base is None else base
    options = dict(base.kernel_options)
    for key, attr in (
        ("accel_factor", "accel_factor"),
        ("g11_model", "g11_model"),
        ("g12_mode", "g12_mode"),
    ):
        if getattr(args, attr) is not None:
            options[key] = getattr(args, attr)
    model = {
        "chi": base.chi if args.chi is None else args.chi,
        "fractal_dimension": base.fractal_dimension if args.Df is None else args.Df,
        "response_time_model": base.response_time_model
        if args.response_time_model is None
        else args.response_time_model,
    }
    options = check_kernel_model(
        model["chi"], model["fractal_dimension"], model["response_time_model"], options
    )
    return {**model, **options}


def build_parser() -> argparse.ArgumentParser:
    """The ``smolagg`` argument parser."""
    from smolagg import __version__
    from smolagg.design import MODELS, SOLVERS
    from smolagg.solvers import METHODS

    parser = _Parser(
        prog="smolagg",
        description="Reduced-order agglomeration of adhesive micro-particles in turbulence "
        "(Chen, Li & Marshall 2019). SI units; times in seconds unless they carry a unit "
        "(10s, 5ms, 20T0 with the paper's T0 = 0.1 ms).",
    )
    parser.add_argument("--version", action="version", version=f"smolagg {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="store_true", help="show progress bars and log messages"
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    # run -------------------------------------------------------------------------------------
    p = sub.add_parser(
        "run",
        help="engineering design call: agglomerate evolution, tables, plots, summary",
        description="Predict the agglomerate evolution for a scene (default: the paper's "
        "St_k = 5.8, Ad = 64, N = 50, t up to 2 ms = 20 T0) and write tables (CSV/parquet, "
        "units in columns.json), size distributions, PNG plots and a Markdown summary.",
    )
    p.add_argument("--out", type=Path, default=Path("output/run"), help="output folder")
    p.add_argument("--scene", type=Path, help="TOML scene file (SI; see README)")
    p.add_argument("--St", type=_positive_float, help="paper preset: Kolmogorov Stokes number")
    p.add_argument("--Ad", type=_nonneg_float, help="paper preset: adhesion number (Eq. 9)")
    p.add_argument("--sizes", type=size_type, help="largest size N (default 50, the paper's i_C)")
    p.add_argument(
        "--t-end",
        type=str,
        help="end time: seconds, or with a unit (10s, 5ms, 20T0); default 2 ms (paper) or the "
        "scene file's",
    )
    p.add_argument("--theta", type=_unit_float, help="sticking probability Θ (default Eq. 21)")
    p.add_argument("--v-cn", type=_positive_float, help="measured mean normal velocity [m/s]")
    p.add_argument(
        "--breakage-efficiency",
        type=_breakage_efficiency,
        help="share β in [0, 1] of the hits on an agglomerate that break a bond, or head-on "
        "for the a-priori law (default 0: no breakage)",
    )
    p.add_argument(
        "--bond-failure-rate",
        type=_nonneg_float,
        help="spontaneous failure rate S of one bond [1/s] (default 0)",
    )
    p.add_argument(
        "--model",
        choices=list(MODELS),
        default=None,
        help="paper: the seed paper's a-priori kernel and Eq. 21; calibrated: the DNS-DEM "
        "calibration with the head-on Θ; auto: calibrated inside its St_k and Re_lambda range "
        "(default auto, or the scene file's)",
    )
    p.add_argument(
        "--solver",
        choices=list(SOLVERS),
        default=None,
        help="PBE solver; auto grows the size range when the truncation loss passes 1 %% "
        "(default auto, or the scene file's)",
    )
    p.add_argument(
        "--method",
        choices=sorted(METHODS),
        default=None,
        help="integrator (default cvode, or the scene file's)",
    )
    p.add_argument("--format", default="csv", choices=["csv", "parquet"], help="table format")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")

    # kernel ----------------------------------------------------------------------------------
    p = sub.add_parser(
        "kernel",
        help="write the ZWW agglomeration kernel Γ_a(i, j) as a tidy table",
        description="Evaluate Γ_a(i, j) = ΘΓ(i, j) [m³/s] for sizes 1..N: for a scene file "
        "(--scene), or the paper scene at the given St_k and Re_λ (ε, ν, r_p held at the "
        "paper's values).",
    )
    p.add_argument("--scene", type=Path, help="TOML scene file (instead of --St/--Re-lambda)")
    p.add_argument("--St", type=_positive_float, default=None, help="paper scene: St_k (5.8)")
    p.add_argument(
        "--Re-lambda",
        type=_positive_float,
        default=None,
        help="paper scene: Re_λ (default: the paper's 93)",
    )
    p.add_argument(
        "--sizes",
        type=size_type,
        default=50,
        help=f"largest agglomerate size N (<= {KERNEL_TABLE_MAX_SIZES})",
    )
    p.add_argument("--theta", type=_unit_float, default=1.0, help="Θ in [0, 1]")
    p.add_argument("--out", type=Path, required=True, help="output .csv or .parquet")
    _add_kernel_options(p)

    # table -----------------------------------------------------------------------------------
    p = sub.add_parser(
        "table",
        help="precompute a kernel lookup table over (St_k, Re_λ) for CFD codes",
        description="Build a KernelTable (sizes 1..N × St_k × Re_λ) for a scene file's "
        "particles and fluid (--scene) or the paper scene, and save Γ_a [m³/s] with its grids, "
        "metadata and measured interpolation error (.npz or .h5).",
    )
    p.add_argument("--scene", type=Path, help="TOML scene file: its particles, fluid, ε, ν")
    p.add_argument("--sizes", type=size_type, default=50, help="largest agglomerate size N")
    p.add_argument("--theta", type=_unit_float, default=1.0, help="Θ in (0, 1]")
    p.add_argument(
        "--St-range",
        type=_positive_float,
        nargs=2,
        default=(0.05, 100.0),
        metavar=("LOW", "HIGH"),
        help="St_k range, within [1e-3, 1e3]",
    )
    p.add_argument(
        "--Re-range",
        type=_positive_float,
        nargs=2,
        default=(30.0, 1000.0),
        metavar=("LOW", "HIGH"),
        help="Re_λ range, within [21, 1e4]",
    )
    p.add_argument("--out", type=Path, required=True, help="output .npz or .h5")
    p.add_argument(
        "--workers",
        type=count_type,
        default=0,
        help="build the St_k rows as Dask tasks on a local cluster of this many processes "
        "(default 0: here)",
    )
    p.add_argument(
        "--scheduler",
        type=scheduler_address,
        default=None,
        help="build on the running Dask scheduler at tcp://HOST:PORT",
    )
    _add_kernel_options(p)

    # sticking --------------------------------------------------------------------------------
    p = sub.add_parser(
        "sticking",
        help="sticking probability Θ(Ad_n) and its regime",
        description="Θ(Ad_n) of Eq. (21) (default), or the a-priori head-on model. Give "
        "--Ad-n directly, or --Ad (and --St) for the paper scene with an a-priori or measured "
        "<v_cn>.",
    )
    p.add_argument("--Ad-n", type=_nonneg_float, help="adhesion number on <v_cn> (Eq. 20)")
    p.add_argument("--Ad", type=_nonneg_float, help="paper preset: Ad (Eq. 9)")
    p.add_argument("--St", type=_positive_float, default=5.8, help="paper preset: St_k")
    p.add_argument("--v-cn", type=_positive_float, help="measured mean normal velocity [m/s]")
    p.add_argument(
        "--bridge", default="hermite", choices=["hermite", "linear"], help="Θ on 30 < Ad_n < 50"
    )
    p.add_argument("--model", default="eq21", choices=["eq21", "head-on"], help="sticking model")
    p.add_argument(
        "--alpha",
        type=_nonneg_float,
        default=None,
        help="head-on: damping α (default: the particles' 0.2)",
    )

    # infer -----------------------------------------------------------------------------------
    p = sub.add_parser(
        "infer",
        help="Θ from a size-distribution table (Eq. 16) with a bootstrap uncertainty",
        description="Read a size-distribution table (dnsdem's size_distribution.parquet or a "
        "CSV/parquet with columns time, size, count), fit κ(t) (Eq. 14) and invert it for Θ "
        "(Eq. 16) against the PBE of the scene; the uncertainty is a bootstrap over the "
        "primaries (counts resampled per snapshot).",
    )
    p.add_argument("table", type=Path, help="size-distribution table (.csv or .parquet)")
    p.add_argument(
        "--scene",
        type=Path,
        help="TOML scene file (default: the table's run "
        "folder's scene.toml for dnsdem data, else the paper scene)",
    )
    p.add_argument(
        "--time-unit",
        default="auto",
        choices=["auto", "s", "T0"],
        help="unit of the table's time column (auto: T0 for dnsdem tables)",
    )
    p.add_argument(
        "--t-max",
        type=str,
        default=None,
        help="use snapshots up to this time (seconds or with a unit)",
    )
    p.add_argument("--sizes", type=size_type, default=50, help="largest size N of the PBE")
    p.add_argument("--bootstrap", type=size_type, default=200, help="bootstrap resamples")
    p.add_argument("--seed", type=int, default=0, help="random seed of the bootstrap")
    p.add_argument("--out", type=Path, default=None, help="write κ(t), Θ(t) as .csv/.parquet")

    # sweep -----------------------------------------------------------------------------------
    from smolagg.sweep.cli import add_arguments as add_sweep_arguments

    p = sub.add_parser(
        "sweep",
        help="design sweeps, uncertainty and Sobol sensitivity, serial or on Dask",
        description="Run a design sweep (grid, Sobol, Latin-hypercube or Saltelli sample) "
        "serially or on Dask; results go to a parquet dataset that a rerun resumes; then "
        "write the report (quantiles, Sobol indices, plots, summary).",
    )
    add_sweep_arguments(p)
    return parser


# --------------------------------------------------------------------------------------------
def _scene_inputs(path: Path | None):
    from smolagg.design import DesignInputs

    return None if path is None else DesignInputs.from_toml(path)


def _cmd_kernel(args: argparse.Namespace) -> int:
    import numpy as np
    import pandas as pd

    from smolagg.io import write_table
    from smolagg.kernels import ZWWKernel
    from smolagg.lookup import scene_at
    from smolagg.params import Scene

    n = args.sizes
    if n > KERNEL_TABLE_MAX_SIZES:
        rows = n * (n + 1) // 2
        raise UsageError(
            f"--sizes {n} gives {rows:.3g} pairs (about {rows * 80 / 1e9:.3g} GB); --sizes must "
            f"be in [1, {KERNEL_TABLE_MAX_SIZES}] (use smolagg.kernels in Python for larger N)"
        )
    base = _scene_inputs(args.scene)
    if base is not None:
        if args.St is not None or args.Re_lambda is not None:
            raise UsageError("--scene cannot be combined with --St/--Re-lambda")
        scene = base.scene
    else:
        st = 5.8 if args.St is None else args.St
        paper = Scene.paper(St_k=st, Ad=64.0)
        re = paper.turbulence.re_lambda if args.Re_lambda is None else args.Re_lambda
        scene = scene_at(paper, st, re)
    kw = _kernel_model(args, base)
    kernel = ZWWKernel.for_scene(
        scene, kw.pop("chi"), kw.pop("fractal_dimension"), kw.pop("response_time_model"), **kw
    )
    i, j = np.triu_indices(n)
    parts = kernel.parts(i + 1, j + 1)
    g0 = scene.saffman_turner_kernel
    if not np.all(np.isfinite(parts["kernel"])):
        raise UsageError("the kernel is not finite for these parameters")
    frame = pd.DataFrame(
        {
            "i": i + 1,
            "j": j + 1,
            "Gamma_a_m3_per_s": args.theta * parts["kernel"],
            "Gamma_over_Gamma0": parts["kernel"] / g0,
            "theta": args.theta,
            "collision_radius_m": parts["collision_radius"],
            "St_i": parts["St_i"],
            "St_j": parts["St_j"],
            "mean_radial_velocity_m_per_s": parts["mean_radial_velocity"],
            "g12": parts["g12"],
        }
    )
    path = write_table(frame, args.out)
    print(
        f"wrote {len(frame)} pairs (i <= j, sizes 1..{n}) to {path}; St_k = {scene.stokes:.4g}, "
        f"Re_lambda = {scene.turbulence.re_lambda:.4g}, r_p/eta = "
        f"{scene.particles.radius / scene.turbulence.kolmogorov_length:.3g}, Gamma(1,1) = "
        f"{frame.Gamma_a_m3_per_s.iloc[0]:.4g} m^3/s (Gamma/Gamma0 = "
        f"{frame.Gamma_over_Gamma0.iloc[0]:.4g})"
    )
    return 0


def _cmd_table(args: argparse.Namespace) -> int:
    from smolagg.lookup import KernelTable, table_grid

    (s0, s1), (r0, r1) = args.St_range, args.Re_range
    st = table_grid("St-range", s0, s1, 24, (1e-3, 1e3))
    re = table_grid("Re-range", r0, r1, 12, (21.0, 1e4))
    base = _scene_inputs(args.scene)
    kw = _kernel_model(args, base)
    scene = None if base is None else base.scene
    table = KernelTable.build(
        scene,
        args.sizes,
        st,
        re,
        args.theta,
        progress=args.verbose,
        workers=args.workers,
        scheduler=args.scheduler,
        **kw,
    )
    path = table.save(args.out)
    e = table.interpolation_error
    print(
        f"wrote {path}: sizes 1..{args.sizes}, {st.size} St_k x {re.size} Re_lambda, r_p/eta = "
        f"{table.metadata['r_p_over_eta']:.3g}; interpolation error max "
        f"{e['max_relative']:.2%}, rms {e['rms_relative']:.3%}"
    )
    return 0


def _cmd_sticking(args: argparse.Namespace) -> int:
    from smolagg.params import Scene
    from smolagg.sticking import REGIME_TEXT, adhesion_normal, sticking_probability

    if (args.Ad_n is None) == (args.Ad is None):
        raise UsageError("give exactly one of --Ad-n or --Ad")
    scene = Scene.paper(St_k=args.St, Ad=64.0 if args.Ad is None else args.Ad)
    if args.Ad_n is not None:
        ad_n = args.Ad_n
        source = "given"
    else:
        ad_n = float(adhesion_normal(scene, args.v_cn))
        source = "measured <v_cn>" if args.v_cn else "a-priori <v_cn> from the ZWW velocity model"
    if args.model == "eq21":
        r = sticking_probability(ad_n, args.bridge)
        regime = str(r.regime)
        print(f"Ad_n = {ad_n:.4g} ({source})")
        print(f"Theta = {float(r.theta):.4g}")
        print(f"regime: {regime} ({REGIME_TEXT[regime]})")
        return 0
    from smolagg.sticking_headon import head_on_sticking_probability

    p = scene.particles
    v = args.v_cn
    if v is None:
        from smolagg.sticking import mean_normal_collision_velocity

        v = mean_normal_collision_velocity(scene)
    alpha = p.damping if args.alpha is None else args.alpha
    stiffness = p.effective_modulus / (p.density * v**2)
    theta = float(head_on_sticking_probability(ad_n, stiffness_ratio=stiffness, alpha=alpha))
    print(f"Ad_n = {ad_n:.4g} ({source})")
    print(f"Theta = {theta:.4g}")
    print(
        f"model: a-priori head-on JKR collisions over Rayleigh-distributed normal impact "
        f"speeds, mean <v_cn> = {v:.4g} m/s, alpha = {alpha:g}, E_ij/(rho_p <v_cn>^2) = "
        f"{stiffness:.4g}"
    )
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from smolagg.design import DesignInputs, design_call

    inputs = DesignInputs.from_cli(args)
    result = design_call(inputs, progress=args.verbose)
    paths = result.write(args.out, table_format=args.format, plots=not args.no_plots)
    print(result.headline())
    for note in result.solver_notes:
        print(f"  solver: {note}")
    if inputs.defaults_used:
        print(f"  defaults used: {'; '.join(inputs.defaults_used)}")
    for name, path in paths.items():
        print(f"  {name}: {path}")
    return 0


def _cmd_infer(args: argparse.Namespace) -> int:
    from smolagg.inference import infer_from_table
    from smolagg.units import parse_time

    base = _scene_inputs(args.scene)
    t_max = None if args.t_max is None else parse_time(args.t_max, "--t-max")
    res = infer_from_table(
        args.table,
        inputs=base,
        time_unit=args.time_unit,
        t_max=t_max,
        sizes=args.sizes,
        n_bootstrap=args.bootstrap,
        seed=args.seed,
        progress=args.verbose,
    )
    print(res.summary())
    if args.out is not None:
        from smolagg.io import write_table

        print(f"  wrote {write_table(res.frame(), args.out)}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from smolagg.sweep.cli import run_command

    return run_command(args)


COMMANDS = {
    "run": _cmd_run,
    "kernel": _cmd_kernel,
    "table": _cmd_table,
    "sticking": _cmd_sticking,
    "infer": _cmd_infer,
    "sweep": _cmd_sweep,
}


class _QuietDask(logging.Filter):
    """Keep Dask's cluster chatter (workers starting, closing, retiring) off the terminal."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.name.startswith("distributed") or record.levelno >= logging.ERROR


def _configure_logging(verbose: bool) -> None:
    """Log to stderr at INFO with ``-v``, else WARNING (Dask's below ERROR dropped); a host
    application's logging (a root logger with handlers) is left alone."""
    root = logging.getLogger()
    if root.handlers:
        return
    level = logging.INFO if verbose else logging.WARNING
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(name)s: %(message)s"))
    if not verbose:
        handler.addFilter(_QuietDask())
    root.addHandler(handler)
    root.setLevel(level)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``smolagg`` console script; returns the exit code."""
    from tqdm.contrib.logging import logging_redirect_tqdm

    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    _configure_logging(args.verbose)
    name = f"smolagg {args.command}"
    with warnings.catch_warnings(record=True) as caught, logging_redirect_tqdm():
        warnings.simplefilter("always")
        try:
            code = COMMANDS[args.command](args)
        except BrokenPipeError:  # `smolagg … | head`: the reader has gone, say nothing more
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 1
        except (ValueError, OSError, KeyError) as exc:
            sys.stderr.write(f"{name}: error: {_first_line(exc)}\n")
            return 2
        except MemoryError:
            sys.stderr.write(f"{name}: error: out of memory (ask for fewer sizes)\n")
            return 2
    for w in dict.fromkeys(" ".join(str(w.message).split()) for w in caught):
        sys.stderr.write(f"{name}: warning: {w}\n")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
