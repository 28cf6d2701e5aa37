"""DEM costs and the projected wall time of the paper scene (``docs/dem-models.md``).

Prints, in one run:

* free flight: cost per particle per particle step (interpolation of u, ω with the Roma kernel
  from a 128³ field + fluid forces + update + the neighbour check), 40 000 particles, and the
  isolated particles' back-to-back flights against stepping all particles together (1 thread;
  in grid-cell order at every step, or in index order between interpolations as the kernels
  do), and the one-step flight exact for linear drag (``isolated_flight = "exact"``) against the
  n_p particle steps, per particle-step equivalent, in the same run;
* contacts: cost per contact per collision step (JKR with sliding, twisting, rolling and
  lubrication, plus the updates of the two particles), on 2 000 bonded doublets;
* the neighbour list (per fluid step) and the spreading of f_P (per fluid step);
* one fluid step of the 128³ DNS (random solenoidal field; pyfftw, 2 threads);
* the projected wall time of the paper scene (128³, 40 000 particles, t = 20, St_k = 5.8,
  Ad = 64), with the number of bonded pairs in dt_C integration taken from a constant-kernel
  Smoluchowski estimate (stated in the table), for the paper's numerics and for the cheaper
  variants (interpolation once per fluid step; reduced stiffness with a longer dt_C);
* the projected wall time of the reference matrix (``validation.matrix``) for three steppers,
  one scene after the other at 2 threads and two at a time at 1 thread each (``python -m
  validation refresh --all --workers 2``; the slow-down of a scene two at a time from whole
  DNS-DEM fluid steps timed alone and in two processes at once), with the spin-up of the
  shared field, and the model against the recorded wall times of the committed runs made two
  at a time.

The particle loops use numba's pool (2 threads here), the fluid step 2 FFTW threads.
"""

from __future__ import annotations

import heapq
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Sequence

import numba
import numpy as np
import pandas as pd

from dnsdem.config import NumericsSection, preset
from dnsdem.dem import state as S
from dnsdem.dem.integrator import DEMIntegrator
from dnsdem.dem.particle_step import commit_flight, step_opening, step_setup
from dnsdem.dem.simulation import build_models
from dnsdem.interpolation import KERNELS, cell_order, spread
from smolagg import jkr
from validation.reference import DATA_DIR

BOX = 2.0 * math.pi


def _free_flight(contact, fluid, field, n, interpolate_every=1, isolated_flight="substeps"):
    integ = DEMIntegrator(
        contact,
        fluid,
        box=BOX,
        interpolate_every=interpolate_every,
        isolated_flight=isolated_flight,
    )
    x = S.random_positions(n, contact.radius, BOX, seed=5, gap=0.05)  # no pair near contact
    p = S.ParticleState(x, np.zeros((n, 3)), np.zeros((n, 3)))
    pairs = integ.pairs(p)
    integ.fluid_step(p, pairs, field, 0.0)  # compile / warm
    t_nb = time.perf_counter()
    pairs = integ.pairs(p, pairs)
    t_nb = time.perf_counter() - t_nb
    k0 = integ.counters.wall_kernel
    s0 = integ.counters.particle_steps
    force = np.zeros((n, 3))
    integ.fluid_step(p, pairs, field, 0.005, force)
    per = (integ.counters.wall_kernel - k0) / (integ.counters.particle_steps - s0)
    t_sp = math.inf
    f_buffer = np.zeros((3, *field.shape[1:]))  # reused and zeroed, as in the simulation
    for _ in range(3):
        t0 = time.perf_counter()
        f_buffer.fill(0.0)
        spread(force, p.position, field.shape[1], out=f_buffer)
        t_sp = min(t_sp, time.perf_counter() - t0)
    return per, t_nb, t_sp


@numba.njit(cache=False)
def _step_by_step_flights(
    fluid, between, pf, x, v, w, buf, box, dt_p, n_p, inv_m, inv_i, force_avg
):  # fmt: skip
    # every particle advanced together, one particle step after the other (the loop that the
    # kernel runs for particles with listed pairs), for the same work as isolated_flight;
    # ``between``: the fluid tuple (visiting order) of the steps that interpolate nothing
    n = x.shape[0]
    taylor = fluid[5] > 1
    for s in range(n_p):
        fresh = s % fluid[5] == 0
        step_opening(0, n, fluid if fresh else between, True, True, True, taylor, fresh, pf, x,
                     v, w, buf, box, dt_p, n_p, inv_m, inv_i, force_avg)  # fmt: skip
        for q in range(n):
            commit_flight(q, buf[3], buf[4], buf[5], x, v, w, box)


def _flight_order_cost(contact, fluid, field, n, interpolate_every=20, repeat=3):
    """(back-to-back, step-by-step in cell order, step-by-step in index order between the
    interpolations) free-flight cost per particle step [s], one thread, the same particles and
    field: the kernel's isolated path against the all-together loop, visiting the particles in
    grid-cell order at every step or, as the kernels do, in index order in between."""
    integ = DEMIntegrator(contact, fluid, box=BOX, interpolate_every=interpolate_every, threads=1)
    x = S.random_positions(n, contact.radius, BOX, seed=5, gap=0.05)
    code, sup = KERNELS[integ.kernel]
    h = BOX / field.shape[1]
    fld = (field, h, code, sup, cell_order(x, h, field.shape[1]), interpolate_every, 0)
    _taylor, buf, inv_m, inv_i, _ = step_setup(
        x, interpolate_every, contact.mass, contact.moment_of_inertia, 1
    )
    steps = integ.n_particle
    stepwise = {}
    for name, between in (("cell", fld), ("index", (*fld[:4], np.arange(n), *fld[5:]))):
        best_ref = math.inf
        for k in range(repeat + 1):
            p = S.ParticleState(x.copy(), np.zeros((n, 3)), np.zeros((n, 3)))
            t0 = time.perf_counter()
            _step_by_step_flights(
                fld, between, integ._pf, p.position, p.velocity, p.angular_velocity, buf, BOX,
                integ.dt_particle, steps, inv_m, inv_i, np.zeros((n, 3)),
            )  # fmt: skip
            if k:  # the first call compiles
                best_ref = min(best_ref, time.perf_counter() - t0)
        stepwise[name] = best_ref
    p = S.ParticleState(x.copy(), np.zeros((n, 3)), np.zeros((n, 3)))
    pairs = integ.pairs(p)
    integ.fluid_step(p, pairs, field, 0.0)
    best = math.inf
    for k in range(repeat):
        k0 = integ.counters.wall_kernel
        integ.fluid_step(p, pairs, field, 0.005 * (k + 1))
        best = min(best, integ.counters.wall_kernel - k0)
    per = n * steps
    return best / per, stepwise["cell"] / per, stepwise["index"] / per


def bonded_doublets(contact, n_pairs: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (2n, 3) of n doublets at the JKR equilibrium distance with
    random orientations and small random velocities; rows k and k + n form doublet k."""
    centres = S.random_positions(n_pairs, 3 * contact.radius, BOX, seed=6)
    d_eq = 2 * contact.radius - jkr.OVERLAP_RATIO_EQUILIBRIUM * contact.critical_overlap
    rng = np.random.default_rng(7)
    u = rng.normal(size=(n_pairs, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    x = np.vstack([centres - 0.5 * d_eq * u, centres + 0.5 * d_eq * u]) % BOX
    return x, rng.normal(0.0, 0.01, x.shape)


def _contacts(contact, fluid, field, n_pairs):
    integ = DEMIntegrator(contact, fluid, box=BOX)
    x, v = bonded_doublets(contact, n_pairs)
    p = S.ParticleState(x, v, np.zeros_like(x))
    pairs = integ.pairs(p)
    integ.fluid_step(p, pairs, field, 0.0)  # forms the bonds, compiles
    c = integ.counters
    k0, ps0 = c.wall_kernel, c.collision_pair_substeps
    pairs = integ.pairs(p, pairs)
    integ.fluid_step(p, pairs, field, 0.005)
    wall = c.wall_kernel - k0
    n_bonds = int(pairs.contact.sum())
    # per bonded pair and collision step, including the updates of its two particles
    return wall / (c.collision_pair_substeps - ps0), n_bonds


def _fluid_step(n_grid, threads, repeats: int = 7):
    """Median wall time [s] of one fluid step with the plans a run uses (FFTW_MEASURE, from
    the wisdom cache once planned) after three untimed steps, and the solver."""
    from dnsdem.navier_stokes import FluidConfig
    from dnsdem.timestepping import FluidSolver

    solver = FluidSolver(FluidConfig(N=n_grid), threads=threads)
    solver.initialize_random()
    solver.advance(3)  # pruned plans, and the first touch of the work arrays, not timed
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        solver.begin_step()
        solver.finish_step(None)
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), solver


#: Committed runs whose work counts stand for each class of matrix scene.
WORK_OF_CLASS = {
    "weak": "dem_paper128_St5.8_Ad1.3",
    "reduced": "dem_paper128_St5.8_Ad13",
    "strong": "dem_paper128_St5.8_Ad64",
    "ghost": "dem_paper128_St5.8_ghost",
}


#: The same classes with the exact flight of isolated particles: the ablation runs of the
#: classes (``docs/validation.md``; the contact-free class has no such run, see
#: :data:`ISOLATED_SHARE_OF_GHOSTS`).
WORK_OF_CLASS_EXACT = {
    "weak": "dem_paper128_St5.8_Ad1.3_ablation_exact_flight",
    "reduced": "dem_paper128_St5.8_Ad13_ablation_exact_flight",
    "strong": "dem_paper128_St5.8_Ad64_ablation_exact_flight",
    "ghost": "dem_paper128_St5.8_ghost",
}


#: The same classes with settled agglomerates crossing fluid steps rigidly
#: (``settled_agglomerates = "rigid"``, with the exact flight), which holds against the seed
#: spread at Ad = 1.3, 13 and 64 (``docs/validation.md``): the ablation runs of the classes.
WORK_OF_CLASS_SETTLED = {
    "weak": "dem_paper128_St5.8_Ad1.3_ablation_rigid_settled",
    "reduced": "dem_paper128_St5.8_Ad13_ablation_rigid_settled",
    "strong": "dem_paper128_St5.8_Ad64_ablation_rigid_settled",
    "ghost": "dem_paper128_St5.8_ghost",
}

#: With the exact flight, the contact-free scenes' share of isolated particle steps is taken
#: from this class's exact-flight run (their committed runs stepped every particle; weak
#: adhesion forms the fewest agglomerates, so its particles are spread most like ghosts).
ISOLATED_SHARE_OF_GHOSTS = "weak"


def _class_work(folder: str, isolated_share: float | None = None) -> tuple[float, ...]:
    """(exact particle steps, stepped particle steps, collision pair sub-steps, dt_C) of a
    committed run. Exact: the steps of isolated particles that crossed fluid steps in one
    exact flight (``isolated_flight = "exact"``; for a run that stepped every particle, the
    share ``isolated_share`` of its particle steps where given) and of the members of
    agglomerates that crossed them rigidly (one exact step per member and fluid step, as an
    isolated particle's). Stepped: every other particle step (each one's trial flight, rolled
    back where the particle meets another)."""
    meta = json.loads((DATA_DIR / folder / "metadata.json").read_text())
    c = meta["counters"]
    num = meta["scene"]["numerics"]
    steps = float(c["particle_steps"])
    exact = 0.0
    if num.get("isolated_flight", "substeps") == "exact":
        exact = float(c["isolated_particle_steps"])
    elif isolated_share is not None:
        exact = isolated_share * steps
    if meta["scene"]["physics"]["contact"] in ("jkr", "elastic"):
        n_sub = round(float(num["dt_particle"]) / float(num["dt_collision"]))
        flagged = float(c["collision_particle_substeps"]) / n_sub
        exact += steps - float(c["free_particle_steps"]) - flagged
    return exact, steps - exact, float(c["collision_pair_substeps"]), float(num["dt_collision"])


def _isolated_share(folder: str) -> float | None:
    """The share of a committed run's particle steps taken by isolated particles in one exact
    flight; None for a run that stepped every particle."""
    meta = json.loads((DATA_DIR / folder / "metadata.json").read_text())
    if meta["scene"]["numerics"].get("isolated_flight") != "exact":
        return None
    c = meta["counters"]
    return float(c["isolated_particle_steps"]) / float(c["particle_steps"])


#: Class "stiff" (full stiffness where bonds last, Ad ≥ 13) takes the work of this class's run
#: (λ = 1/32, same Ad) with its collision sub-steps times the ratio of the two dt_C: the bonds,
#: which carry most pair sub-steps, last as long, and each sub-step is shorter.
STIFF_BASE = "reduced"


def _scene_class(cfg) -> str:
    if cfg.physics.contact in ("ghost", "hit-and-stick"):
        return "ghost"  # no sub-steps: particle steps only
    if cfg.physics.stiffness_scale < 1.0:
        return "strong" if cfg.scene.Ad >= 64 else "reduced"
    return "stiff" if cfg.scene.Ad >= 13 else "weak"


def matrix_projection(
    t_fluid_step: float,
    c_exact: float,
    c_stepped: float,
    c_pair: float,
    c_free_every_step: float | None = None,
    work_of_class: dict[str, str] | None = None,
) -> pd.DataFrame:
    """Projected wall time [min] of every reference scene: its fluid steps at ``t_fluid_step``
    [s] (fluid + neighbour list + spreading), and the particle work of the committed St_k =
    5.8 run of its class (weak adhesion at full stiffness, λ = 1/32 below and from Ad = 64,
    contact-free; full stiffness from Ad = 13 as :data:`STIFF_BASE`; :func:`_class_work`): its
    exact particle steps at ``c_exact``, its stepped particle steps at ``c_stepped`` and its
    collision pair sub-steps at ``c_pair`` [s] each; the particle steps of a scene that
    interpolates u, ω and ∇u at every particle step (``interpolate_every = 1``) all at
    ``c_free_every_step`` where given. ``work_of_class`` names the runs whose work is taken
    (default :data:`WORK_OF_CLASS`); where its weak class flew isolated particles exactly, the
    contact-free class takes that run's isolated share (:data:`ISOLATED_SHARE_OF_GHOSTS`). The
    Stokes number's effect on the collision rate is not modelled."""
    from validation.matrix import SCENES

    classes = work_of_class or WORK_OF_CLASS
    share = _isolated_share(classes[ISOLATED_SHARE_OF_GHOSTS])
    work = {}
    dt_c = {}
    for cls, folder in classes.items():
        *work[cls], dt_c[cls] = _class_work(folder, share if cls == "ghost" else None)
    exact, stepped, pair = work[STIFF_BASE]
    work["stiff"] = (exact, stepped, pair * dt_c[STIFF_BASE] / dt_c["weak"])
    rows = []
    for name, scene in SCENES.items():
        cfg = scene.config()
        cls = _scene_class(cfg)
        exact, stepped, pair = work[cls]
        if c_free_every_step is not None and cfg.numerics.interpolate_every == 1:
            particles = (exact + stepped) * c_free_every_step
        else:
            particles = exact * c_exact + stepped * c_stepped
        n_f = cfg.scene.t_end / cfg.numerics.dt_fluid
        rows.append(
            {
                "scene": name,
                "class": cls,
                "fluid_min": n_f * t_fluid_step / 60.0,
                "particles_min": (particles + pair * c_pair) / 60.0,
            }
        )
    df = pd.DataFrame(rows)
    df["total_min"] = df["fluid_min"] + df["particles_min"]
    return df


def unit_costs(fluid_threads: int) -> dict[str, float]:
    """The costs that the projections use, measured on the paper scene (128³, 40 000
    particles, St_k = 5.8, Ad = 64) with ``fluid_threads`` FFTW threads and numba's pool:
    ``t_fluid``, ``t_nb``, ``t_sp`` [s] per fluid step (fluid step, neighbour list,
    spreading); ``c_free``, ``c_free20``, ``c_exact``, ``c_iso``, ``c_stepwise``,
    ``c_indexed`` [s] per particle step (see the module docstring); ``c_pair`` [s] per bonded
    pair and collision step, on ``n_bonds`` doublets."""
    scene = preset("paper-St5.8-Ad64")
    contact, fluid = build_models(scene)
    t_fluid, solver = _fluid_step(128, fluid_threads)
    field = solver.begin_step().copy()
    n = scene.scene.n_particles
    c_free, t_nb, t_sp = _free_flight(contact, fluid, field, n)
    c_free20, _, _ = _free_flight(contact, fluid, field, n, interpolate_every=20)
    c_exact, _, _ = _free_flight(
        contact, fluid, field, n, interpolate_every=20, isolated_flight="exact"
    )
    c_pair, n_bonds = _contacts(contact, fluid, field, 2000)
    c_iso, c_stepwise, c_indexed = _flight_order_cost(contact, fluid, field, n)
    return {
        "t_fluid": t_fluid, "t_nb": t_nb, "t_sp": t_sp, "c_free": c_free,
        "c_free20": c_free20, "c_exact": c_exact, "c_pair": c_pair, "n_bonds": n_bonds,
        "c_iso": c_iso, "c_stepwise": c_stepwise, "c_indexed": c_indexed,
    }  # fmt: skip


#: Scenes at a time in the matrix projection's second column, each with one numba and one
#: FFTW thread: ``python -m validation refresh --all --workers 2`` on the 2 cores.
MATRIX_WORKERS = 2
#: Bonded doublets (at rest in their JKR equilibrium, small random velocities) among the
#: 40 000 particles of :func:`scene_step`; the others are free.
SCENE_STEP_DOUBLETS = 8000


def scene_step(threads: int, n_steps: int = 10, barrier: tuple[str, int] | None = None) -> float:
    """Median wall time [s] of one whole DNS-DEM fluid step of the matrix's St_k = 5.8, Ad =
    64 scene (λ = 1/32) with dnsdem's default stepper, as the time loop of
    :class:`dnsdem.dem.simulation.Simulation` takes it (fluid half-steps, neighbour list,
    particle kernel, spreading of f_P), at ``threads`` FFTW threads and numba's pool, after
    three untimed steps: 40 000 particles, :data:`SCENE_STEP_DOUBLETS` bonded doublets and
    the rest free at random, in a random solenoidal 128³ field. ``barrier`` = (folder,
    processes): once set up, wait for that many processes to be ready (:func:`_wait_for_all`)
    before stepping, so that processes measured at once step at the same time."""
    import tempfile

    from dnsdem.config import parse_scene
    from dnsdem.dem.simulation import Simulation
    from dnsdem.navier_stokes import FluidConfig
    from dnsdem.timestepping import FluidSolver
    from validation.matrix import SCENES

    data = SCENES["paper128_St5.8_Ad64"].config(threads).as_dict()
    for key in ("isolated_flight", "settled_agglomerates"):
        data["numerics"][key] = getattr(NumericsSection(), key)
    scene = parse_scene(data)
    with tempfile.TemporaryDirectory() as tmp:
        sim = Simulation(scene, tmp, progress=False)
    integ, contact = sim.integrator, sim.contact
    solver = FluidSolver(FluidConfig(N=128, dt=scene.numerics.dt_fluid), threads=threads)
    solver.initialize_random()
    solver.advance(3)
    xd, vd = bonded_doublets(contact, SCENE_STEP_DOUBLETS)
    n_free = scene.scene.n_particles - 2 * SCENE_STEP_DOUBLETS
    xf = S.random_positions(n_free, contact.radius, BOX, seed=8, gap=0.05)
    x = np.vstack([xd, xf])
    p = S.ParticleState(x, np.vstack([vd, np.zeros_like(xf)]), np.zeros_like(x))
    force = np.zeros((p.n, 3))
    f_buffer = np.empty((3, 128, 128, 128))
    pairs = integ.pairs(p)
    if barrier is not None:
        _wait_for_all(*barrier)
    times = []
    for k in range(3 + n_steps):
        t0 = time.perf_counter()
        field = solver.begin_step()
        pairs = integ.pairs(p, pairs)
        force[:] = 0.0
        integ.fluid_step(p, pairs, field, k * scene.numerics.dt_fluid, force)
        f_p = spread(force * (-1.0 / sim.fluid.fluid_density), p.position, 128, box=BOX,
                     out=f_buffer, clear_out=True)  # fmt: skip
        solver.finish_step(f_p)
        times.append(time.perf_counter() - t0)
    return float(np.median(times[3:]))


def _wait_for_all(folder: str, processes: int, timeout: float = 600.0) -> None:
    """Mark this process ready in ``folder`` and wait until ``processes`` are."""
    from pathlib import Path

    Path(folder, f"ready-{os.getpid()}").touch()
    end = time.monotonic() + timeout
    while len(list(Path(folder).glob("ready-*"))) < processes:
        if time.monotonic() > end:
            raise TimeoutError(f"fewer than {processes} processes ready in {folder}")
        time.sleep(0.01)


def side_by_side_steps(workers: int = MATRIX_WORKERS) -> list[float]:
    """:func:`scene_step` with one thread, measured by ``workers`` processes at once, which
    start stepping together (each sharing the cores, caches and memory bus with the others,
    their phases interleaving as the scenes of ``validation refresh --workers`` do). One time
    [s] per process."""
    import tempfile

    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    with tempfile.TemporaryDirectory(prefix="bench-dem-") as tmp:
        cmd = [
            sys.executable, "-m", "benchmarks.bench_dem", "--scene-step", tmp, str(workers),
        ]  # fmt: skip
        procs = [
            subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env)
            for _ in range(workers)
        ]
        outs = [p.communicate()[0] for p in procs]
    for p in procs:
        if p.returncode:
            raise RuntimeError(f"{' '.join(cmd)} failed with exit code {p.returncode}")
    return [float(json.loads(out.strip().splitlines()[-1])["t_step"]) for out in outs]


def slow_down(t_alone: float, t_side: Sequence[float]) -> float:
    """How many times its wall time alone (``t_alone`` [s] a step) a scene takes when
    ``len(t_side)`` run at once, each stepping at ``t_side`` [s]: the harmonic mean of
    ``t_side`` over ``t_alone`` (the processes' summed rate is the throughput)."""
    rates = sum(1.0 / t for t in t_side)
    return len(t_side) / (rates * t_alone)


def schedule_wall(minutes: Sequence[float], workers: int) -> float:
    """Wall time [min] of tasks of ``minutes`` taken in this order by ``workers`` workers,
    each starting the next task as soon as it is free (as a Dask cluster of single-task
    workers works through the submitted scenes)."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    free_at = [0.0] * workers
    for m in minutes:
        heapq.heapreplace(free_at, free_at[0] + float(m))
    return max(free_at)


def matrix_spinups() -> list[int]:
    """Fluid steps (spin-up and averaging) of each distinct stationary field that the matrix
    scenes need, once each (scenes with equal fields share the cached one)."""
    from dnsdem.dem.simulation import spinup_of
    from dnsdem.spinup import cache_key
    from validation.matrix import SCENES

    steps = {}
    for scene in SCENES.values():
        cfg = scene.config()
        if cfg.fluid.compute_spinup:
            config, settings = spinup_of(cfg)
            key = (config.N, cache_key(config, settings))
            steps[key] = settings.steps + settings.average_steps
    return list(steps.values())


def main() -> None:
    u = unit_costs(2)
    t_fluid, t_nb, t_sp = u["t_fluid"], u["t_nb"], u["t_sp"]
    c_free, c_free20, c_exact, c_pair = u["c_free"], u["c_free20"], u["c_exact"], u["c_pair"]
    c_iso, c_stepwise, c_indexed = u["c_iso"], u["c_stepwise"], u["c_indexed"]
    n_bonds = int(u["n_bonds"])
    n = preset("paper-St5.8-Ad64").scene.n_particles
    dt_f, dt_p = 0.005, 2.5e-4
    t_end = 20.0
    n_f = t_end / dt_f
    # Bonded pairs: constant-kernel Smoluchowski with Γ = 5Γ0 (the paper's Fig. 2a at Ad = 64
    # falls from 11 towards ~4), Θ = 1: N_agg = N/(1 + t/τ), τ = 2/(n0 Γ); bonds = N − N_agg.
    n0 = n / BOX**3
    tau = 2.0 / (n0 * 5.0 * 3.36e-5)
    ts = np.linspace(0.0, t_end, 201)
    bonds = n - n / (1.0 + ts / tau)
    mean_bonds = float(np.trapezoid(bonds, ts) / t_end)
    t_other = n_f * (t_fluid + t_nb + t_sp)
    print("DEM costs (paper scene: 128^3, 40 000 particles, St_k = 5.8, Ad = 64)")
    print(f"  free flight / particle / particle step : {c_free * 1e9:8.1f} ns  (u, w every step)")
    print(
        f"  ... interpolating once per fluid step  : {c_free20 * 1e9:8.1f} ns  "
        f"(ratio {c_free / c_free20:.1f}x)"
    )
    print(
        f"  ... one exact step per fluid step      : {c_exact * 1e9:8.1f} ns  "
        f"(ratio {c_free20 / c_exact:.1f}x; isolated particles only, the others step)"
    )
    print(
        f"  free flight back to back (1 thread)    : {c_iso * 1e9:8.1f} ns  against "
        f"{c_stepwise * 1e9:.1f} ns stepping all particles together (ratio "
        f"{c_stepwise / c_iso:.2f}x)"
    )
    print(
        f"  ... together, index order between      : {c_indexed * 1e9:8.1f} ns  against "
        f"{c_stepwise * 1e9:.1f} ns in cell order at every step (ratio "
        f"{c_stepwise / c_indexed:.2f}x; the kernels' order)"
    )
    print(
        f"  contact / pair / collision step        : {c_pair * 1e9:8.1f} ns  "
        f"({n_bonds} doublets; incl. their particles' updates)"
    )
    print(f"  neighbour list (40 000) / fluid step   : {t_nb * 1e3:8.1f} ms")
    print(f"  spreading f_P / fluid step             : {t_sp * 1e3:8.1f} ms")
    print(f"  fluid step 128^3 (2 threads)           : {t_fluid * 1e3:8.1f} ms")
    print(
        f"Projected wall time to t = {t_end:g} ({n_f:.0f} fluid steps); mean bonds "
        f"{mean_bonds:.0f} (Smoluchowski estimate, tau = {tau:.0f})"
    )
    print(f"  {'variant':44s} {'fluid+nl':>9s} {'free':>7s} {'contact':>8s} {'total':>7s}  [min]")
    for label, cf, dt_c in (
        ("paper (interp. every dt_p, dt_C = 6.25e-6)", c_free, 6.25e-6),
        ("interp. every dt_F, dt_C = 6.25e-6", c_free20, 6.25e-6),
        ("interp. every dt_F, dt_C = 2.5e-5", c_free20, 2.5e-5),
        ("interp. every dt_F, λ = 1/32, dt_C = 6.25e-5 (*)", c_free20, 6.25e-5),
    ):
        t_free = n * (t_end / dt_p) * cf
        t_cont = mean_bonds * (t_end / dt_c) * c_pair
        total = t_free + t_cont + t_other
        print(
            f"  {label:44s} {t_other / 60:9.1f} {t_free / 60:7.1f} {t_cont / 60:8.1f} "
            f"{total / 60:7.1f}  (goal 30; ratio {total / 1800:.2f})"
        )
    print(
        "  (*) the numerics of the committed 128³ Ad = 64 run: stiffness_scale λ = 1/32 keeps B "
        "and the critical limits\n"
        "      and lengthens contacts 4x, so dt_C = 6.25e-5 resolves a contact at v_cn = 0.2 "
        "with 114 steps\n"
        "      (the paper's dt_C resolves the λ = 1 material with 285); the cost per pair and "
        "step does not depend on λ"
    )
    variants = matrix_variants(u)
    m = variants[MATRIX_STEPPER]
    print(
        f"Projected wall time of the reference matrix ({len(m)} scenes, one after the other, "
        "2 threads; work counts of the committed St_k = 5.8 run of each class):"
    )
    by = m.groupby("class")[["fluid_min", "particles_min", "total_min"]].agg(["count", "sum"])
    for cls in by.index:
        print(
            f"  {cls:8s} {int(by.loc[cls, ('total_min', 'count')]):2d} scenes: "
            f"fluid {by.loc[cls, ('fluid_min', 'sum')]:7.0f}  particles "
            f"{by.loc[cls, ('particles_min', 'sum')]:7.0f}  total "
            f"{by.loc[cls, ('total_min', 'sum')]:7.0f} min"
        )
    print(
        f"  whole matrix: {m['total_min'].sum() / 60:.1f} h (goal 4 h; the fluid alone "
        f"{m['fluid_min'].sum() / 60:.1f} h at this machine's FFT floor)"
    )
    # the floor of one scene: every fluid step's fluid, neighbour list and spreading, and
    # every particle in one exact flight (its interpolation of u, ω, ∇u); no collisions at all
    floor = n_f * (t_fluid + t_nb + t_sp + n * (dt_f / dt_p) * c_exact)
    print(
        f"  floor of one scene (no collision at all, every particle one exact step per fluid "
        f"step): {floor / 60:.1f} min (goal of the Ad = 64 scene end to end: 10 min)"
    )
    for label in (EXACT, SETTLED):
        if label in variants:
            mv = variants[label]
            print(
                f"  whole matrix with {label} (work of its runs): "
                f"{mv['total_min'].sum() / 60:.1f} h (particles "
                f"{mv['particles_min'].sum() / 60:.1f} h against "
                f"{m['particles_min'].sum() / 60:.1f} h)"
            )
    _print_side_by_side(u, variants)


#: The steppers of the matrix projection: the matrix's own, the exact flight of isolated
#: particles, and with it the rigid crossing of settled agglomerates.
MATRIX_STEPPER, EXACT, SETTLED = (
    "matrix stepper (isolated_flight = 'substeps')",
    "isolated_flight = 'exact'",
    "... and settled_agglomerates = 'rigid'",
)


def matrix_variants(costs: dict[str, float]) -> dict[str, pd.DataFrame]:
    """:func:`matrix_projection` at the unit ``costs`` (:func:`unit_costs`) for each stepper,
    each with the work of its own runs: :data:`MATRIX_STEPPER` (:data:`WORK_OF_CLASS`, every
    particle step at the back-to-back flight's cost), :data:`EXACT`
    (:data:`WORK_OF_CLASS_EXACT`) and :data:`SETTLED` (:data:`WORK_OF_CLASS_SETTLED`), where
    the particles with listed pairs step together (``c_indexed``) and the others take one exact
    step (``c_exact``); the variants whose runs are all committed."""
    per_fluid_step = costs["t_fluid"] + costs["t_nb"] + costs["t_sp"]
    c_pair, c_every = costs["c_pair"], costs["c_free"]
    out = {}
    for label, classes, c_stepped in (
        (MATRIX_STEPPER, WORK_OF_CLASS, costs["c_iso"]),
        (EXACT, WORK_OF_CLASS_EXACT, costs["c_indexed"]),
        (SETTLED, WORK_OF_CLASS_SETTLED, costs["c_indexed"]),
    ):
        if all((DATA_DIR / f / "metadata.json").exists() for f in classes.values()):
            out[label] = matrix_projection(
                per_fluid_step, costs["c_exact"], c_stepped, c_pair, c_every, classes
            )
    return out


def _print_side_by_side(alone: dict[str, float], variants: dict[str, pd.DataFrame]) -> None:
    t_alone = scene_step(2)
    sides = side_by_side_steps()
    # a scene two at a time takes this many times its wall time alone at 2 threads: the
    # workers' summed rate sets the throughput, so the harmonic mean of their step times
    slow = slow_down(t_alone, sides)
    t_fluid_one_alone, _ = _fluid_step(128, 1)
    spin_steps = sum(matrix_spinups())
    # refresh spins each missing field up first, in one task at 1 thread; the scenes wait
    spin_two = spin_steps * alone["t_fluid"] / 60.0
    spin_one = spin_steps * t_fluid_one_alone / 60.0
    print(
        f"The matrix {MATRIX_WORKERS} scenes at a time, 1 thread each (`python -m validation "
        f"refresh --all --workers {MATRIX_WORKERS}`):"
    )
    print(
        f"  whole fluid step of the Ad = 64 scene ({SCENE_STEP_DOUBLETS} doublets, the rest "
        f"free): {t_alone:.3f} s alone at 2 threads, "
        + " + ".join(f"{t:.3f}" for t in sides)
        + f" s for {MATRIX_WORKERS} at once at 1 thread each: each scene {slow:.2f}x its time "
        f"alone, {MATRIX_WORKERS / slow:.2f}x the throughput"
    )
    print(
        f"  the spin-up of the matrix's {len(matrix_spinups())} shared field(s), {spin_steps} "
        f"fluid steps: {spin_two:.0f} min at 2 threads, {spin_one:.0f} min at 1 thread "
        f"({t_fluid_one_alone * 1e3:.1f} ms a step), included below"
    )
    side_variants = {}
    for label, df in variants.items():
        side_variants[label] = df.assign(total_min=df["total_min"] * slow)
    print(f"  {'stepper':46s} {'one after the other':>20s} {f'{MATRIX_WORKERS} at a time':>12s}")
    for label, df in variants.items():
        serial = (spin_two + df["total_min"].sum()) / 60.0
        parallel = (
            spin_one + schedule_wall(side_variants[label]["total_min"], MATRIX_WORKERS)
        ) / 60.0
        print(f"  {label:46s} {serial:18.1f} h {parallel:10.1f} h  (goal 4 h)")
    _print_model_check(side_variants)


#: Committed runs made two at a time at one thread each with the settled crossing, in the
#: code the projection measures (``dnsdem/data/dem_README.md``): the check of the model.
SIDE_BY_SIDE_RUNS = (
    "dem_paper128_St5.8_Ad1.3_seed2_ablation_rigid_settled",
    "dem_paper128_St5.8_Ad1.3_seed3_ablation_rigid_settled",
    "dem_paper128_St5.8_Ad13_ablation_rigid_settled",
    "dem_paper128_St5.8_Ad64_ablation_rigid_settled",
)


def model_check(side_variants: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The recorded wall time [min] of each of :data:`SIDE_BY_SIDE_RUNS` (``run.json``)
    against the side-by-side projection of its scene with :data:`SETTLED`."""
    proj = side_variants[SETTLED].set_index("scene")["total_min"]
    rows = []
    for folder in SIDE_BY_SIDE_RUNS:
        run = json.loads((DATA_DIR / folder / "run.json").read_text())
        scene = folder.removeprefix("dem_")
        rows.append(
            {
                "run": scene,
                "date": run["date"],
                "measured_min": float(run["wall_time_s"]) / 60.0,
                "model_min": float(proj[scene]),
            }
        )
    df = pd.DataFrame(rows)
    df["measured_over_model"] = df["measured_min"] / df["model_min"]
    return df


def _print_model_check(side_variants: dict[str, pd.DataFrame]) -> None:
    if SETTLED not in side_variants or not all(
        (DATA_DIR / f / "run.json").exists() for f in SIDE_BY_SIDE_RUNS
    ):
        return
    check = model_check(side_variants)
    print(
        "  check: committed runs made two at a time at 1 thread with the settled crossing "
        "(their wall times in their own minute of this VM; the model at this run's costs "
        "and slow-down)"
    )
    for r in check.itertuples():
        print(
            f"    {r.run:52s} {r.date}: {r.measured_min:5.1f} min measured, "
            f"{r.model_min:5.1f} min modelled ({r.measured_over_model:.2f}x)"
        )


if __name__ == "__main__":
    if sys.argv[1:2] == ["--scene-step"]:  # one process of side_by_side_steps
        barrier = (sys.argv[2], int(sys.argv[3]))
        print(json.dumps({"t_step": scene_step(1, barrier=barrier)}))
    else:
        main()
