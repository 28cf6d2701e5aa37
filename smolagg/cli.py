"""Command-line interface: ``smolagg run | kernel | table | sticking``.

Bad input gives one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

log = logging.getLogger("smolagg")


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr, exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


class UsageError(ValueError):
    """A bad command line that argparse itself cannot see."""


def _positive_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not x > 0 or x == float("inf"):
        raise argparse.ArgumentTypeError(f"must be in (0, inf), got {text}")
    return x


def _nonneg_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not x >= 0 or x == float("inf"):
        raise argparse.ArgumentTypeError(f"must be in [0, inf), got {text}")
    return x


def _size(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def _add_kernel_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("kernel model (ZWW options; defaults are the documented choices)")
    g.add_argument("--chi", type=_positive_float, default=1.64, help="χ of Eq. (13) [-]")
    g.add_argument("--Df", type=_positive_float, default=1.64, help="D_f of Eq. (13) [-]")
    g.add_argument("--accel-factor", type=_nonneg_float, default=1.0, help="F_A [-] (default 1)")
    g.add_argument(
        "--g11-model",
        default="onishi",
        choices=["onishi", "reade-collins", "reade-collins-relambda", "none"],
        help="monodisperse RDF fit (default onishi)",
    )
    g.add_argument("--g12-mode", default="normalised", choices=["normalised", "raw"])
    g.add_argument(
        "--response-time-model",
        default="mass-gyration",
        choices=["mass-gyration", "solid-sphere", "primary"],
        help="agglomerate response time reading (default mass-gyration)",
    )


def _kernel_kwargs(args: argparse.Namespace) -> dict:
    return {
        "chi": args.chi,
        "fractal_dimension": args.Df,
        "response_time_model": args.response_time_model,
        "accel_factor": args.accel_factor,
        "g11_model": args.g11_model,
        "g12_mode": args.g12_mode,
    }


def build_parser() -> argparse.ArgumentParser:
    """The ``smolagg`` argument parser."""
    parser = _Parser(
        prog="smolagg",
        description="Reduced-order agglomeration of adhesive micro-particles in turbulence "
        "(Chen, Li & Marshall 2019). SI units unless a flag says otherwise.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    # run -------------------------------------------------------------------------------------
    p = sub.add_parser(
        "run",
        help="engineering design call: agglomerate evolution, tables, plots, summary",
        description="Predict the agglomerate evolution for a scene (default: the paper's "
        "St_k = 5.8, Ad = 64, N = 50, t up to 20 paper time units) and write a DataFrame "
        "(CSV/parquet), size distributions, PNG plots and a Markdown summary.",
    )
    p.add_argument("--out", type=Path, default=Path("output/run"), help="output folder")
    p.add_argument("--scene", type=Path, help="TOML scene file (SI; see README)")
    p.add_argument("--St", type=_positive_float, help="paper preset: Kolmogorov Stokes number")
    p.add_argument("--Ad", type=_nonneg_float, help="paper preset: adhesion number (Eq. 9)")
    p.add_argument("--sizes", type=_size, help="largest size N (default 50, the paper's i_C)")
    p.add_argument(
        "--t-end", type=_positive_float, help="end time in the paper's time unit T0 (default 20)"
    )
    p.add_argument("--theta", type=_nonneg_float, help="sticking probability Θ (default Eq. 21)")
    p.add_argument("--v-cn", type=_positive_float, help="measured mean normal velocity [m/s]")
    p.add_argument("--method", default="cvode", help="PBE solver (default cvode)")
    p.add_argument("--format", default="csv", choices=["csv", "parquet"])
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")

    # kernel ----------------------------------------------------------------------------------
    p = sub.add_parser(
        "kernel",
        help="write the ZWW agglomeration kernel Γ_a(i, j) as a tidy table",
        description="Evaluate Γ_a(i, j) = ΘΓ(i, j) [m³/s] for sizes 1..N on the paper scene "
        "at the given St_k and Re_λ (ε, ν, r_p held at the paper's values).",
    )
    p.add_argument("--St", type=_positive_float, default=5.8, help="Kolmogorov Stokes number")
    p.add_argument("--Re-lambda", type=_positive_float, default=None, help="Re_λ (default: paper)")
    p.add_argument("--sizes", type=_size, default=50, help="largest agglomerate size N")
    p.add_argument("--theta", type=_nonneg_float, default=1.0, help="Θ in [0, 1]")
    p.add_argument("--out", type=Path, required=True, help="output .csv or .parquet")
    _add_kernel_options(p)

    # table -----------------------------------------------------------------------------------
    p = sub.add_parser(
        "table",
        help="precompute a kernel lookup table over (St_k, Re_λ) for CFD codes",
        description="Build a KernelTable (sizes 1..N × St_k × Re_λ) and save it with its "
        "metadata and measured interpolation error (.npz or .h5).",
    )
    p.add_argument("--sizes", type=_size, default=50)
    p.add_argument("--theta", type=_nonneg_float, default=1.0)
    p.add_argument("--St-range", type=_positive_float, nargs=2, default=(0.05, 100.0))
    p.add_argument("--Re-range", type=_positive_float, nargs=2, default=(30.0, 1000.0))
    p.add_argument("--out", type=Path, required=True, help="output .npz or .h5")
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
    p.add_argument("--bridge", default="hermite", choices=["hermite", "linear"])
    p.add_argument("--model", default="eq21", choices=["eq21", "head-on"])
    p.add_argument("--alpha", type=_nonneg_float, default=None, help="head-on: damping α")
    return parser


# --------------------------------------------------------------------------------------------
def _cmd_kernel(args: argparse.Namespace) -> int:
    import numpy as np
    import pandas as pd

    from smolagg.io import write_table
    from smolagg.kernels import ZWWKernel
    from smolagg.lookup import scene_at
    from smolagg.params import Scene

    base = Scene.paper(St_k=args.St, Ad=64.0)
    re = base.turbulence.re_lambda if args.Re_lambda is None else args.Re_lambda
    scene = scene_at(base, args.St, re)
    kw = _kernel_kwargs(args)
    kernel = ZWWKernel.for_scene(
        scene, kw.pop("chi"), kw.pop("fractal_dimension"), kw.pop("response_time_model"), **kw
    ).with_sticking(args.theta)
    n = args.sizes
    i, j = np.triu_indices(n)
    parts = kernel.base.parts(i + 1, j + 1)
    g0 = scene.saffman_turner_kernel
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
        f"Re_lambda = {scene.turbulence.re_lambda:.4g}, Gamma(1,1)/Gamma0 = "
        f"{frame.Gamma_over_Gamma0.iloc[0]:.4g}"
    )
    return 0


def _cmd_table(args: argparse.Namespace) -> int:
    import numpy as np

    from smolagg.lookup import KernelTable

    (s0, s1), (r0, r1) = args.St_range, args.Re_range
    if s1 <= s0 or r1 <= r0:
        raise UsageError("--St-range and --Re-range need LOW < HIGH")
    kw = _kernel_kwargs(args)
    per_decade_st, per_decade_re = 24, 12
    st = np.geomspace(s0, s1, int(np.ceil(per_decade_st * np.log10(s1 / s0))) + 1)
    re = np.geomspace(r0, r1, int(np.ceil(per_decade_re * np.log10(r1 / r0))) + 1)
    table = KernelTable.build(None, args.sizes, st, re, args.theta, **kw)
    path = table.save(args.out)
    e = table.interpolation_error
    print(
        f"wrote {path}: sizes 1..{args.sizes}, {st.size} St_k x {re.size} Re_lambda; "
        f"interpolation error max {e['max_relative']:.2%}, rms {e['rms_relative']:.3%}"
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
    result = design_call(inputs)
    paths = result.write(args.out, table_format=args.format, plots=not args.no_plots)
    print(result.headline())
    for name, path in paths.items():
        print(f"  {name}: {path}")
    return 0


COMMANDS = {"run": _cmd_run, "kernel": _cmd_kernel, "table": _cmd_table, "sticking": _cmd_sticking}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``smolagg`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(name)s: %(message)s",
    )
    try:
        return COMMANDS[args.command](args)
    except (ValueError, OSError, KeyError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"smolagg {args.command}: error: {msg}\n")
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
