"""A DNS-DEM run: the fluid solver and the particles coupled step by step (seed Sec. II).

Reads top to bottom as the run does: models from the scene; the fluid from the cached spin-up
(:func:`dnsdem.spinup.stationary_field`); particles at random non-overlapping positions
(seeded) with v = u(X) and Ω = ω(X)/2; then, per fluid step n,

1. (u^n, ω^n) on the nodes from :meth:`FluidSolver.begin_step` (``docs/dem-models.md``,
   coupling);
2. the particles advance over dt_F in that frozen field (:class:`DEMIntegrator`), logging the
   contact events;
3. two-way coupling: f_P = −spread(⟨F^F⟩)/ρ_f of the step-averaged fluid force on the
   particles, at their end-of-step positions, enters :meth:`FluidSolver.finish_step`;
   one-way: f_P = 0. In ``fluid.mode = "frozen"`` the spun-up field is held (tests, studies).

With ``contact = "hit-and-stick"`` the bonded particles move as rigid agglomerates (no contact
mechanics, no lubrication; :mod:`dnsdem.dem.rigid`); the collision log, the agglomerate
snapshots and the checkpoints are those of the other kinds (the bonds are the contact flags).

Agglomerate snapshots are taken every ``output_every``; a checkpoint (fluid + particles + logs,
one HDF5 file written atomically) every ``checkpoint_seconds`` of wall time and at the end. A
run restarted on the same output folder continues from the checkpoint; the continuation is
bit-identical to an uninterrupted run (same threads, same FFTW wisdom), and so are its tables
and metadata (wall-clock fields aside): ε and Γ0 are those of the field at t = 0, stored in the
checkpoint and read back on a resume (``docs/dem-models.md``, run bookkeeping). Outputs:
parquet tables ``collisions``, ``agglomerates``, ``size_distribution``, ``kernel``,
``pair_statistics`` (non-adhesive kinds), ``fluid_history`` (ε, u′ and ε/ε(0) of the fluid at
every output time: the turbulence the particles saw, two-way coupled) and ``metadata.json``.

The output folder (and the spin-up cache folder, if the spin-up is to be computed) must be
writable and have room for a checkpoint; otherwise the run is refused before any work.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from dnsdem import __version__
from dnsdem.config import SceneConfig, parse_scene
from dnsdem.dem import agglomerates as ag
from dnsdem.dem.collisions import (
    CollisionLog,
    collision_kernel,
    contact_pair_statistics,
    saffman_turner_kernel,
)
from dnsdem.dem.contact import (
    ContactModel,
    Lubrication,
    NormalDamping,
    NormalElastic,
    Rolling,
    Sliding,
)
from dnsdem.dem.fluid_forces import FluidForceModel
from dnsdem.dem.integrator import DEMIntegrator
from dnsdem.dem.state import PairTable, ParticleState, random_positions
from dnsdem.dem.tracers import TracerIntegrator
from dnsdem.interpolation import interpolate, spread
from dnsdem.io import check_folder, checkpoint_bytes

__all__ = ["RunResult", "Simulation", "build_models", "spinup_of"]

log = logging.getLogger(__name__)

BOX = 2.0 * math.pi
CHECKPOINT = "checkpoint.h5"


def build_models(scene: SceneConfig) -> tuple[ContactModel, FluidForceModel]:
    """The contact and fluid-force models of a scene (paper units)."""
    s, ph, mt = scene.scene, scene.physics, scene.material
    kind = ph.contact
    gamma = s.surface_energy if kind in ("jkr", "hit-and-stick") else 0.0
    phi = 4.0 * math.pi * s.n_particles * s.radius**3 / (3.0 * BOX**3)
    contact = ContactModel(
        kind=kind,
        radius=s.radius,
        density=s.density,
        normal=NormalElastic(mt.youngs_modulus, mt.poisson_ratio, gamma),
        damping=NormalDamping(mt.damping),
        sliding=Sliding(friction=mt.friction),
        rolling=Rolling(rolling_angle=mt.rolling_angle, damping=mt.rolling_damping),
        lubrication=Lubrication(
            enabled=ph.lubrication, viscosity=1.0e-3, in_contact=ph.lubrication_in_contact
        ),
        stiffness_scale=ph.stiffness_scale,
    )
    fluid = FluidForceModel(
        radius=s.radius,
        viscosity=1.0e-3,
        volume_fraction=phi,
        log_base=mt.log_base,
        saffman=ph.lift,
        magnus=ph.lift,
    )
    return contact, fluid


#: Scene settings that change how a run is executed, not what it computes: a run may resume
#: with other values (another thread count on a busier machine, another checkpoint interval).
EXECUTION_SETTINGS = (("fluid", "threads"), ("scene", "checkpoint_seconds"))


def spinup_of(scene: SceneConfig):
    """The fluid case and spin-up step counts of a scene's stationary field, as
    (:class:`~dnsdem.navier_stokes.FluidConfig`, :class:`~dnsdem.spinup.SpinupSettings`):
    scenes that give equal pairs share one cached field (``dnsdem.spinup.cache_path``)."""
    from dnsdem.navier_stokes import FluidConfig
    from dnsdem.spinup import SpinupSettings

    fl = scene.fluid
    settings = SpinupSettings(steps=fl.spinup_steps, average_steps=fl.average_steps)
    return FluidConfig(N=fl.N, dt=scene.numerics.dt_fluid), settings


def _physics_of(scene: dict) -> dict:
    # through parse_scene, so that a key added later with its default compares equal
    settled = None
    try:
        parsed = parse_scene(json.loads(json.dumps(scene)))
        scene, settled = parsed.as_dict(), parsed.settled_stepping
    except ValueError:  # not a scene of this version: compared as stored, so it differs
        pass
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in scene.items()}
    if settled is not None:  # "auto" compares equal to the stepping it chose
        out["numerics"]["settled_agglomerates"] = settled
    for section, key in EXECUTION_SETTINGS:
        if isinstance(out.get(section), dict):
            out[section].pop(key, None)
    return out


@dataclass(frozen=True)
class RunResult:
    """Summary of a run (or of the part done in this call).

    Attributes
    ----------
    output_dir : folder of the tables; time : particle time reached [T0]; complete : t_end
    reached; wall_time : seconds in this call; collisions : collisions so far; largest :
    largest agglomerate at the end; summary : Γ/Γ0, ⟨v_cn⟩, sticking fraction, Ad_n
    """

    output_dir: Path
    time: float
    complete: bool
    wall_time: float
    collisions: int
    largest: int
    summary: dict


class Simulation:
    """One scene, run in ``output_dir`` (module docstring).

    Parameters
    ----------
    scene : SceneConfig; output_dir : folder (created); cache_dir : spin-up cache folder
    progress : show a tqdm bar on stderr
    """

    def __init__(
        self,
        scene: SceneConfig,
        output_dir: str | os.PathLike,
        *,
        cache_dir: str | os.PathLike | None = None,
        progress: bool = True,
    ) -> None:
        self.scene = scene
        self.out = Path(output_dir)
        fl = scene.fluid
        need = checkpoint_bytes(fl.N, scene.scene.n_particles, fl.mode == "frozen")
        check_folder(self.out, "output folder", need)
        if fl.compute_spinup:
            from dnsdem.fft import default_cache_dir

            cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
            check_folder(cache, "spin-up cache folder", checkpoint_bytes(fl.N))
        self.cache_dir = cache_dir
        self.progress = progress
        self.contact, self.fluid = build_models(scene)
        num = scene.numerics
        self.integrator: DEMIntegrator | TracerIntegrator
        if scene.physics.motion == "tracer":
            self.integrator = TracerIntegrator(
                scene.scene.radius,
                box=BOX,
                dt_fluid=num.dt_fluid,
                kernel=num.kernel,
                v_max=num.v_max,
            )
        else:
            self.integrator = self._dem_integrator(scene)
        self.fluid_config, self.spinup_settings = spinup_of(scene)
        self.n_steps = scene.n_fluid_steps
        self.output_stride = max(1, round(scene.scene.output_every / num.dt_fluid))

    def _dem_integrator(self, scene: SceneConfig) -> DEMIntegrator:
        num = scene.numerics
        return DEMIntegrator(
            self.contact,
            self.fluid,
            box=BOX,
            dt_fluid=num.dt_fluid,
            dt_particle=num.dt_particle,
            dt_collision=num.dt_collision,
            kernel=num.kernel,
            v_max=num.v_max,
            flag_gap=num.flag_gap_ratio * scene.scene.radius,
            min_contact_steps=num.min_contact_steps,
            interpolate_every=num.interpolate_every,
            threads=scene.fluid.threads,
            isolated_flight=num.isolated_flight,
            settled_agglomerates=scene.settled_stepping,
            settle_speed=num.settle_speed,
            soft_every=num.soft_every,
        )

    # --- set-up -------------------------------------------------------------------------------
    def _fluid_solver(self):
        from dnsdem.spinup import stationary_field

        f = self.scene.fluid
        field = stationary_field(
            self.fluid_config,
            self.spinup_settings,
            self.cache_dir,
            compute=f.compute_spinup,
            threads=f.threads,
            progress=self.progress,
        )
        return field.solver(threads=f.threads)

    def _initial_particles(self, field6: np.ndarray) -> ParticleState:
        s = self.scene.scene
        x = random_positions(s.n_particles, s.radius, BOX, s.seed)
        uo = interpolate(field6, x, box=BOX, kernel=self.scene.numerics.kernel)
        return ParticleState(x, uo[:, :3].copy(), 0.5 * uo[:, 3:].copy())

    # --- checkpoints --------------------------------------------------------------------------
    def _save(
        self, solver, step, particles, pairs, log_, snaps, pstats, fhist, frozen_field, start
    ) -> None:
        from dnsdem.io import save_checkpoint

        form = np.array(log_._form, dtype=float).reshape(-1, 8)
        brk = np.array(log_._break, dtype=float).reshape(-1, 2)
        arrays = {
            "x": particles.position,
            "v": particles.velocity,
            "w": particles.angular_velocity,
            "pi": pairs.i,
            "pj": pairs.j,
            "contact": pairs.contact,
            "hist": pairs.hist,
            "form": form,
            "break": brk,
            "snapshots": np.array(snaps, dtype=float).reshape(-1, 3),
            "pair_stats": np.array(pstats, dtype=float).reshape(-1, 4),
            "fluid_history": np.array(fhist, dtype=float).reshape(-1, 3),
        }
        if frozen_field is not None:
            arrays["frozen_field"] = frozen_field
        attrs = {
            "dem_step": int(step),
            "next_event_id": int(self.integrator.next_event_id),
            "scene": self.scene.as_dict(),
            "counters": vars(self.integrator.counters),
            "epsilon_at_start": start[0],
            "gamma0": start[1],
        }
        save_checkpoint(self.out / CHECKPOINT, solver, arrays=arrays, attrs=attrs)

    def _load(self, solver):
        from dnsdem.io import load_checkpoint, restore_solver

        ck = load_checkpoint(self.out / CHECKPOINT)
        saved = _physics_of(ck.attrs.get("scene") or {})
        if saved != _physics_of(self.scene.as_dict()):
            raise ValueError(f"the checkpoint in {self.out} belongs to a different scene")
        restore_solver(solver, ck)
        a = ck.arrays
        particles = ParticleState(a["x"], a["v"], a["w"])
        pairs = PairTable(a["pi"], a["pj"], a["contact"].astype(np.int8), a["hist"], particles.n)
        log_ = CollisionLog(particles.n, self.scene.numerics.stick_time)
        for row in a["form"]:
            log_._form.append(
                (
                    int(row[0]),
                    row[1],
                    int(row[2]),
                    int(row[3]),
                    row[4],
                    int(row[5]),
                    int(row[6]),
                    bool(row[7]),
                )
            )
        for row in a["break"]:
            log_._break.append((int(row[0]), row[1]))
        self.integrator.next_event_id = int(ck.attrs["next_event_id"])
        for k, v in ck.attrs["counters"].items():
            setattr(self.integrator.counters, k, v)
        snaps = [tuple(r) for r in a["snapshots"]]
        pstats = [tuple(r) for r in a["pair_stats"]]
        # a checkpoint of an older dnsdem has no fluid history: it starts at the resume
        fhist = [tuple(r) for r in a.get("fluid_history", np.zeros((0, 3)))]
        if "epsilon_at_start" in ck.attrs:
            start = (float(ck.attrs["epsilon_at_start"]), float(ck.attrs["gamma0"]))
        else:  # a checkpoint of an older dnsdem: ε of the field at the resume step
            log.warning("%s has no ε at t = 0; using that of the resumed field", self.out)
            start = self._start_values(solver)
        return (
            int(ck.attrs["dem_step"]),
            particles,
            pairs,
            log_,
            snaps,
            pstats,
            fhist,
            a.get("frozen_field"),
            start,
        )

    @staticmethod
    def _fluid_row(solver, t: float) -> tuple[float, float, float]:
        # (t, ε = 2ν Σk²E, u′ = (2q/3)^{1/2}) of the solver's current field
        q, _qf, ens = solver.energies
        return (float(t), 2.0 * solver.config.nu * ens, math.sqrt(max(2.0 * q / 3.0, 0.0)))

    def _start_values(self, solver) -> tuple[float, float]:
        # ε = 2ν Σk²E of the field and Γ0 = (8πε/(15ν))^{1/2}(2r_p)³ (seed Sec. III.A)
        eps = 2.0 * solver.config.nu * solver.energies[2]
        return eps, saffman_turner_kernel(eps, solver.config.nu, self.scene.scene.radius)

    def _count_wall(self, since: float) -> float:
        """Add the time loop's wall time since ``since`` to the checkpointed counter; the time
        lost after the last checkpoint of a killed call is not counted (it is recomputed)."""
        now = time.perf_counter()
        self.integrator.counters.wall_steps += now - since
        return now

    # --- main loop ----------------------------------------------------------------------------
    def run(self, *, stop_after_steps: int | None = None) -> RunResult:
        """Run (or resume) to t_end; ``stop_after_steps`` (≥ 1) ends this call early
        (checkpointed)."""
        if stop_after_steps is not None and (
            isinstance(stop_after_steps, bool)
            or int(stop_after_steps) != stop_after_steps
            or stop_after_steps < 1
        ):
            raise ValueError(f"stop_after_steps must be an integer >= 1, got {stop_after_steps!r}")
        t_wall = time.perf_counter()
        sc = self.scene
        dt = sc.numerics.dt_fluid
        solver = self._fluid_solver()
        frozen = sc.fluid.mode == "frozen"
        two_way = sc.physics.coupling == "two-way" and not frozen
        resume = (self.out / CHECKPOINT).exists()
        if resume:
            (step, particles, pairs, log_, snaps, pstats, fhist, frozen_field, start) = self._load(
                solver
            )
            log.info("resuming %s at t = %g", self.out, step * dt)
        else:
            step = 0
            start = self._start_values(solver)
            frozen_field = solver.begin_step().copy() if frozen else None
            field0 = frozen_field if frozen else solver.begin_step()
            particles = self._initial_particles(field0)
            pairs = self.integrator.pairs(particles)
            log_ = CollisionLog(particles.n, sc.numerics.stick_time)
            snaps, pstats = [], []
            self._snapshot(0.0, particles, pairs, snaps, pstats)
            fhist = [self._fluid_row(solver, 0.0)]
        eps0, gamma0 = start
        end = (
            self.n_steps
            if stop_after_steps is None
            else min(self.n_steps, step + int(stop_after_steps))
        )
        bar = self._bar(step)
        last_ck = segment = time.perf_counter()
        n_grid = solver.config.N
        force_avg = np.zeros((particles.n, 3))
        f_buffer = None
        largest = int(max((r[1] for r in snaps if r[0] == snaps[-1][0]), default=1))
        while step < end:
            field = frozen_field if frozen else solver.begin_step()
            pairs = self.integrator.pairs(particles, pairs)
            bi, bj = self._bonds(pairs)
            force_avg[:] = 0.0
            batch = self.integrator.fluid_step(particles, pairs, field, step * dt, force_avg)
            log_.add(batch, bi, bj)
            if not frozen:
                f_p = None
                if two_way:
                    if f_buffer is None:
                        f_buffer = np.empty((3, n_grid, n_grid, n_grid))
                    # one field reused (no 50 MB allocation per step), zeroed by the threads
                    f_p = spread(
                        force_avg * (-1.0 / self.fluid.fluid_density),
                        particles.position,
                        n_grid,
                        box=BOX,
                        kernel=sc.numerics.kernel,
                        out=f_buffer,
                        clear_out=True,
                    )
                solver.finish_step(f_p)
            step += 1
            if step % self.output_stride == 0 or step == self.n_steps:
                largest = self._snapshot(step * dt, particles, pairs, snaps, pstats)
                fhist.append(self._fluid_row(solver, step * dt))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(
                    t=f"{step * dt:.3f}", collisions=len(log_), largest=largest, refresh=False
                )
            if step % 200 == 0:
                log.info(
                    "t = %.3f: %d collisions, largest agglomerate %d, %.0f s",
                    step * dt,
                    len(log_),
                    largest,
                    time.perf_counter() - t_wall,
                )
            if time.perf_counter() - last_ck > sc.scene.checkpoint_seconds:
                segment = self._count_wall(segment)
                self._save(
                    solver, step, particles, pairs, log_, snaps, pstats, fhist, frozen_field, start
                )
                last_ck = time.perf_counter()
        if bar is not None:
            bar.close()
        self._count_wall(segment)
        self._save(solver, step, particles, pairs, log_, snaps, pstats, fhist, frozen_field, start)
        wall = time.perf_counter() - t_wall
        t_now = step * dt
        summary = log_.summary(
            0.0,
            max(t_now, dt),
            BOX**3,
            gamma0,
            t_now=t_now,
            surface_energy=sc.scene.surface_energy
            if sc.physics.contact in ("jkr", "hit-and-stick")
            else None,
            density=sc.scene.density,
            radius=sc.scene.radius,
        )
        if sc.physics.contact == "ghost":  # overlaps, not contacts: no sticking outcome
            summary["sticking_fraction"] = math.nan
        self._write_tables(log_, snaps, pstats, fhist, t_now, gamma0, eps0, wall, summary)
        return RunResult(self.out, t_now, step >= self.n_steps, wall, len(log_), largest, summary)

    def _bar(self, step: int):
        if not self.progress:
            return None
        from tqdm import tqdm

        return tqdm(total=self.n_steps, initial=step, unit="step", desc=self.scene.scene.name)

    def _bonds(self, pairs: PairTable) -> tuple[np.ndarray, np.ndarray]:
        # the contact graph; ghosts overlap but never bond
        if self.scene.physics.contact == "ghost":
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return pairs.in_contact()

    def _snapshot(self, t, particles, pairs, snaps, pstats) -> int:
        bi, bj = self._bonds(pairs)
        s = ag.snapshot(t, particles.position, bi, bj, BOX, self.scene.scene.radius)
        for a, rg in zip(s.sizes.tolist(), s.gyration_radius.tolist(), strict=True):
            snaps.append((t, a, rg))
        if self.scene.physics.contact in ("ghost", "elastic"):
            st = contact_pair_statistics(
                particles.position,
                particles.velocity,
                pairs.i,
                pairs.j,
                BOX,
                self.scene.scene.radius,
            )
            pstats.append((t, st.radial_distribution, st.mean_radial_speed, st.n_pairs))
        return s.largest

    def _write_tables(self, log_, snaps, pstats, fhist, t_now, gamma0, eps0, wall, summary) -> None:
        out = self.out
        fh = pd.DataFrame(fhist, columns=["time", "epsilon", "u_rms"])
        fh["epsilon_over_start"] = fh["epsilon"] / eps0
        fh.to_parquet(out / "fluid_history.parquet", index=False)
        n = self.scene.scene.n_particles
        log_.table(t_now).to_parquet(out / "collisions.parquet", index=False)
        sn = pd.DataFrame(snaps, columns=["time", "size", "gyration_radius"])
        sn["size"] = sn["size"].astype("int64")
        sn.to_parquet(out / "agglomerates.parquet", index=False)
        dist = sn.groupby(["time", "size"]).size().rename("count").reset_index()
        dist["n_over_n0"] = dist["count"] / n
        dist["P"] = dist["size"] * dist["n_over_n0"]
        dist.to_parquet(out / "size_distribution.parquet", index=False)
        df = log_.table(t_now)
        df = df[~df["intra"]]
        width = self.scene.scene.output_every
        edges = np.arange(0.0, t_now + 0.5 * width, width)
        if edges.size < 2:
            edges = np.array([0.0, max(t_now, self.scene.numerics.dt_fluid)])
        tc, gam = collision_kernel(df["time"].to_numpy(), n, BOX**3, edges)
        pd.DataFrame({"time": tc, "gamma": gam, "gamma_over_gamma0": gam / gamma0}).to_parquet(
            out / "kernel.parquet", index=False
        )
        if pstats:
            ps = pd.DataFrame(pstats, columns=["time", "g_contact", "mean_abs_wr", "n_pairs"])
            ps["n_pairs"] = ps["n_pairs"].astype("int64")  # a resumed run reads them as floats
            ps.to_parquet(out / "pair_statistics.parquet", index=False)
        fits, kappas = {}, {}
        for t in sorted(set(sn["time"])):
            sel = sn[sn["time"] == t]
            snap = ag.AgglomerateSnapshot(
                t,
                n,
                BOX**3,
                self.scene.scene.radius,
                sel["size"].to_numpy(),
                sel["gyration_radius"].to_numpy(),
            )
            kf = snap.kappa_fit()
            if kf is not None:
                kappas[f"{t:g}"] = {
                    "kappa": kf.kappa,
                    "kappa_std": kf.kappa_std,
                    "n_points": kf.n_points,
                }
            fit = snap.fractal_fit()
            if fit is not None:
                fits[f"{t:g}"] = {
                    "chi": fit.chi,
                    "D_f": fit.fractal_dimension,
                    "n_samples": fit.n_samples,
                }
        c = self.integrator.counters
        meta = {
            "code_version": __version__,
            "scene": self.scene.as_dict(),
            "seed": self.scene.scene.seed,
            "fluid_config": self.fluid_config.as_dict(),
            "time": t_now,
            "wall_time_last_call": wall,
            "epsilon_at_start": eps0,
            "gamma0": gamma0,
            "summary": summary,
            "fractal_fits": fits,
            "kappa_fits": kappas,
            "counters": vars(c),
            "models": {"contact": repr(self.contact), "fluid": repr(self.fluid)},
            "settled_stepping": self.scene.settled_stepping,
        }
        tmp = out / ".metadata.json.tmp"
        try:
            tmp.write_text(json.dumps(meta, indent=2, default=str))
            os.replace(tmp, out / "metadata.json")
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
