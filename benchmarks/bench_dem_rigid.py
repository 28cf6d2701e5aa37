"""Cost of a fluid step with hit-and-stick rigid agglomerates against the JKR contact kind.

The same bonded configuration for both kinds (paper scene, 128³ field, 40 000 particles of
r_p = 0.01): 2 000 doublets at the JKR equilibrium distance (as ``bench_dem._contacts`` builds
them) and 36 000 free particles (early stage), and 20 000 doublets (every particle bonded).
JKR integrates each doublet with dt_C sub-steps through the roll-back path; hit-and-stick
moves it as one rigid body at dt_p; "stick, stepwise" moves the free bodies (no unbonded pair
in reach) with everyone else, step by step, instead of one body after the other over the whole
fluid step (the default where u is interpolated every dt_p, bit-identical; with u once per
dt_F both columns step everyone); "stick, exact" is ``isolated_flight = "exact"``: isolated
particles and free bodies cross the fluid step in one step exact for linear drag, and the
ratio "stick/exact" is what that saves. The baseline is the same 40 000 particles all free.
Timed fluid steps (dt_F = 20 dt_p) after a warm-up step that compiles the kernel and forms
the bonds (best of three); kernel wall time only (no neighbour list); u, ω interpolated every
dt_p (the paper) or once per dt_F.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from dnsdem.config import preset
from dnsdem.dem import state as S
from dnsdem.dem.integrator import DEMIntegrator
from dnsdem.dem.rigid import make_rigid_step_kernel
from dnsdem.dem.simulation import build_models
from smolagg import jkr

BOX = 2.0 * math.pi


def _field(n: int) -> np.ndarray:
    g = np.arange(n) * BOX / n
    x, y, z = np.meshgrid(g, g, g, indexing="ij", sparse=True)
    f = np.empty((6, n, n, n))
    for c in range(6):
        f[c] = 0.3 * np.sin((c + 1) * x + y) * np.cos(z - c)
    return f


def _configuration(radius: float, d_eq: float, n_pairs: int, n_free: int) -> S.ParticleState:
    centres = S.random_positions(n_pairs + n_free, 3 * radius, BOX, seed=6)
    rng = np.random.default_rng(7)
    u = rng.normal(size=(n_pairs, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    c = centres[:n_pairs]
    x = np.vstack([c - 0.5 * d_eq * u, c + 0.5 * d_eq * u, centres[n_pairs:]]) % BOX
    v = rng.normal(0.0, 0.01, x.shape)
    return S.ParticleState(x, v, np.zeros_like(x))


def _step_cost(
    contact, fluid, field, p: S.ParticleState, interpolate_every: int, repeat: int = 3,
    stepwise: bool = False, flight: str = "substeps",
):  # fmt: skip
    integ = DEMIntegrator(
        contact, fluid, box=BOX, interpolate_every=interpolate_every, isolated_flight=flight
    )
    if stepwise:
        integ._kernel = make_rigid_step_kernel(True, fluid.saffman, fluid.magnus, False)
    p = p.copy()
    pairs = integ.pairs(p)
    integ.fluid_step(p, pairs, field, 0.0)  # compiles, forms the bonds
    c = integ.counters
    best = math.inf
    for k in range(repeat):
        k0 = c.wall_kernel
        pairs = integ.pairs(p, pairs)
        integ.fluid_step(p, pairs, field, 0.005 * (k + 1))
        best = min(best, c.wall_kernel - k0)
    return best, int(pairs.contact.sum())


def main() -> None:
    scene = preset("paper-St5.8-Ad64")
    jkr_model, fluid = build_models(scene)
    stick = dataclasses.replace(
        jkr_model,
        kind="hit-and-stick",
        lubrication=dataclasses.replace(jkr_model.lubrication, enabled=False),
    )
    field = _field(scene.fluid.N)
    r = jkr_model.radius
    d_eq = 2 * r - jkr.OVERLAP_RATIO_EQUILIBRIUM * jkr_model.critical_overlap
    n_total = 40_000
    print(f"Fluid step cost [s], {n_total} particles at 128^3 (best of 3 steps)")
    print(f"  {'configuration':34s} {'interp.':>7s} {'all free':>9s} {'jkr':>9s} {'stick':>9s}"
          f" {'stepwise':>9s} {'exact':>9s}  {'jkr/stick':>9s} {'stepwise/stick':>14s}"
          f" {'stick/free':>10s} {'stick/exact':>11s}")  # fmt: skip
    free = _configuration(r, d_eq, 0, n_total)
    for n_pairs in (2000, 20_000):
        bonded = _configuration(r, d_eq, n_pairs, n_total - 2 * n_pairs)
        label = f"{n_pairs} doublets + {n_total - 2 * n_pairs} free"
        for every in (1, 20):
            t_free, _ = _step_cost(stick, fluid, field, free, every)
            t_jkr, b_jkr = _step_cost(jkr_model, fluid, field, bonded, every)
            t_stick, b_stick = _step_cost(stick, fluid, field, bonded, every)
            t_step, b_step = _step_cost(stick, fluid, field, bonded, every, stepwise=True)
            t_exact, b_exact = _step_cost(stick, fluid, field, bonded, every, flight="exact")
            if not b_jkr == b_stick == b_step == b_exact == n_pairs:
                raise RuntimeError(
                    f"bonds: jkr {b_jkr}, stick {b_stick}, stepwise {b_step}, exact {b_exact}, "
                    f"expected {n_pairs}"
                )
            print(
                f"  {label:34s} {'dt_p' if every == 1 else 'dt_F':>7s} {t_free:9.3f} "
                f"{t_jkr:9.3f} {t_stick:9.3f} {t_step:9.3f} {t_exact:9.3f}  "
                f"{t_jkr / t_stick:9.2f} {t_step / t_stick:14.2f} {t_stick / t_free:10.2f} "
                f"{t_stick / t_exact:11.2f}"
            )


if __name__ == "__main__":
    main()
