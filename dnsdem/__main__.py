"""Command line of dnsdem's fluid solver.

    python -m dnsdem spinup --N 128 [--resume] [--cache DIR] [--threads 2]
    python -m dnsdem taylor-green --N 32 --nu 0.000625 --dt 0.01 --T 0.1 --scheme rk4|ab2
    python -m dnsdem run scene.toml | preset NAME | presets    (particle runs: dnsdem.dem)

``spinup`` runs (or resumes) the cached spin-up and prints its time-averaged statistics as
JSON; ``taylor-green`` prints the final kinetic energy ½⟨|u|²⟩ as JSON. Bad input: one line on
stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        sys.stderr.write(f"dnsdem: error: {message}\n")
        raise SystemExit(2)


#: Largest CFL number max|u| dt/Δx accepted for the Taylor–Green run (both schemes are stable
#: well below it; at dt = 10, N = 32 the energy becomes NaN).
MAX_CFL = 1.0

#: Sub-commands handled by the particle CLI, ``python -m dnsdem.dem``.
DEM_COMMANDS = ("run", "preset", "presets")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="python -m dnsdem",
        description="dnsdem fluid solver; `run`, `preset`, `presets` go to the particle CLI "
        "(python -m dnsdem.dem)",
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("spinup", help="spin up forced turbulence to the stationary state")
    s.add_argument("--N", type=int, default=128)
    s.add_argument("--nu", type=float, default=0.001)
    s.add_argument("--dt", type=float, default=0.005)
    s.add_argument("--q0", type=float, default=None, help="target kinetic energy")
    s.add_argument("--kf", type=float, default=3.5, help="forced band 0 < |k| < kf")
    s.add_argument("--tau-r", type=float, default=0.05, help="energy relaxation time")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--k-peak", type=float, default=2.5, help="peak of the initial spectrum")
    s.add_argument("--dealias", default="2/3")
    s.add_argument("--steps", type=int, default=5000)
    s.add_argument("--average-steps", type=int, default=3000)
    s.add_argument("--sample-every", type=int, default=20)
    s.add_argument("--threads", type=int, default=1)
    s.add_argument("--cache", default=None, help="cache folder (default $DNSDEM_CACHE)")
    s.add_argument("--resume", action="store_true")
    s.add_argument("--checkpoint-minutes", type=float, default=3.0)
    s.add_argument("--no-progress", action="store_true")
    s.add_argument("--reference-out", default=None, help="write the statistics JSON here")
    t = sub.add_parser("taylor-green", help="Taylor-Green decay; prints the final energy")
    t.add_argument("--N", type=int, default=32)
    t.add_argument("--nu", type=float, default=0.000625)
    t.add_argument("--dt", type=float, default=0.01)
    t.add_argument("--T", type=float, default=0.1)
    t.add_argument("--scheme", default="rk4")
    t.add_argument("--backend", default="pyfftw")
    t.add_argument("--threads", type=int, default=1)
    return p


def _taylor_green(a) -> dict:
    import numpy as np

    from dnsdem.initial import taylor_green
    from dnsdem.navier_stokes import FluidConfig
    from dnsdem.timestepping import FluidSolver

    if not (a.T > 0 and math.isfinite(a.T)):
        raise ValueError(f"T must be in (0, inf), got {a.T!r}")
    cfg = FluidConfig(N=a.N, nu=a.nu, dt=a.dt, scheme=a.scheme, forcing=None)
    nsteps = round(a.T / a.dt)
    if nsteps < 1:
        raise ValueError(f"T = {a.T:g} is below dt = {a.dt:g}: no time step would be taken")
    solver = FluidSolver(cfg, threads=a.threads, backend=a.backend)
    solver.set_spectrum(taylor_green(solver.plan))
    cfl = float(np.max(np.abs(solver.velocity()))) * a.dt / (2.0 * math.pi / a.N)
    if cfl > MAX_CFL:
        raise ValueError(
            f"dt = {a.dt:g} is unstable at N = {a.N}: the CFL number max|u| dt/dx = {cfl:.3g} "
            f"exceeds {MAX_CFL:g}"
        )
    solver.advance(nsteps)
    u = solver.velocity()
    k = 0.5 * float(np.mean(np.sum(u * u, axis=0)))
    return {
        "N": a.N,
        "nu": a.nu,
        "dt": a.dt,
        "T": nsteps * a.dt,
        "scheme": a.scheme,
        "kinetic_energy": k,
    }


def _spinup(a) -> dict:
    from dnsdem.forcing import LundgrenForcing
    from dnsdem.navier_stokes import FluidConfig
    from dnsdem.spinup import SpinupSettings, reference_record, spinup

    forcing = LundgrenForcing(q0=a.q0 if a.q0 is not None else 0.113, k_f=a.kf, tau_r=a.tau_r)
    cfg = FluidConfig(
        N=a.N, nu=a.nu, dt=a.dt, dealias=a.dealias, forcing=forcing, seed=a.seed, k_peak=a.k_peak
    )
    settings = SpinupSettings(a.steps, a.average_steps, a.sample_every)
    if not (a.checkpoint_minutes > 0):
        raise ValueError(f"checkpoint-minutes must be > 0, got {a.checkpoint_minutes!r}")
    field = spinup(
        cfg,
        settings,
        cache_dir=a.cache,
        threads=a.threads,
        resume=a.resume,
        checkpoint_seconds=60.0 * a.checkpoint_minutes,
        progress=not a.no_progress,
    )
    out = {"path": str(field.path), "complete": field.complete}
    if field.average is not None:
        rec = reference_record(field)
        out.update(rec)
        if a.reference_out:
            with open(a.reference_out, "w") as fh:
                json.dump(rec, fh, indent=2)
                fh.write("\n")
    return out


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    if args and args[0] in DEM_COMMANDS:
        from dnsdem.dem.__main__ import main as dem_main

        return dem_main(args)
    """Entry point; returns the exit code."""
    a = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(name)s %(message)s", stream=sys.stderr
    )
    try:
        result = _taylor_green(a) if a.command == "taylor-green" else _spinup(a)
    except ValueError as exc:
        sys.stderr.write(f"dnsdem: error: {exc}\n")
        return 2
    print(json.dumps(result, indent=None if a.command == "taylor-green" else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
