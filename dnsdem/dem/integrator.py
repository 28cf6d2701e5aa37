"""Multiple-time-step particle integrator: the driver (seed Sec. II.A.3;
``docs/dem-models.md``, time stepping).

One call of :meth:`DEMIntegrator.fluid_step` advances the particles over one fluid step dt_F
with the fluid velocity and vorticity frozen on the grid, in one call of a compiled kernel:

* :func:`dnsdem.dem.soft_kernel.make_soft_step_kernel` for ``"jkr"``, ``"elastic"`` and
  ``"ghost"``: dt_F/dt_p particle steps of free flight, with the particles that meet a neighbour
  rolled back and re-integrated with dt_C sub-steps and the contact laws;
* :func:`dnsdem.dem.rigid.make_rigid_step_kernel` for ``"hit-and-stick"``: bonded particles move
  as rigid agglomerates, touching spheres bond, no contact mechanics.

With ``settled_agglomerates = "rigid"`` the soft kernel first moves the agglomerates that are
free and settled as rigid bodies over the whole fluid step (:mod:`dnsdem.dem.settled`).

Both start every particle step the same way (:mod:`dnsdem.dem.particle_step`) and share one
argument layout (:func:`make_fluid_step_kernel`). The driver builds the neighbour list once per
fluid step (search radius r_s = 2r_p + flag_gap + 2 v_max dt_F + skin), carries the contact
histories over, averages the fluid force on the particles over the step (for the two-way
coupling), and turns the kernel's events into an :class:`EventBatch` and its error code into
an :class:`IntegrationError` (NaN, a collision resolved by fewer than ``min_contact_steps``
collision steps (Hertz estimate t_c(v_cn)/dt_C), an event-buffer overflow, a rigid agglomerate
spanning half the box).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from dnsdem.config import ISOLATED_FLIGHTS, settled_stepping
from dnsdem.dem import contact as C
from dnsdem.dem.events import (
    ERR_OK,
    ERROR_TEXT,
    EVENT_BROKEN,
    EVENT_FORMED,
    EventBatch,
    event_buffers,
)
from dnsdem.dem.fluid_forces import FluidForceModel
from dnsdem.dem.neighbors import pair_list
from dnsdem.dem.rigid import make_rigid_step_kernel
from dnsdem.dem.soft_kernel import make_soft_step_kernel
from dnsdem.dem.state import PairTable, ParticleState
from dnsdem.interpolation import KERNELS, cell_order
from smolagg._checks import choice, positive

__all__ = [
    "DEMIntegrator",
    "EventBatch",
    "IntegrationError",
    "StepCounters",
    "make_fluid_step_kernel",
    "neighbour_table",
]


class IntegrationError(RuntimeError):
    """The particle integration cannot continue (NaN, contact too coarse, overflow)."""


@dataclass
class StepCounters:
    """Work counters accumulated over the run (for the benchmark and the progress bar)."""

    particle_steps: int = 0
    free_particle_steps: int = 0
    collision_particle_substeps: int = 0
    collision_pair_substeps: int = 0
    agglomerate_steps: int = 0
    isolated_particle_steps: int = 0
    formations: int = 0
    breaks: int = 0
    wall_kernel: float = 0.0
    wall_neighbors: float = 0.0
    #: wall time [s] of the time loop (fluid and particles) summed over the calls of a resumed
    #: run up to its last checkpoint: what the run would have cost uninterrupted
    wall_steps: float = 0.0


def make_fluid_step_kernel(
    kind: int,
    lub: bool,
    fluid_on: bool,
    saffman: bool,
    magnus: bool,
    settle_speed: float = 0.0,
    soft_every: int = 1,
):
    """The compiled fluid-step kernel for one combination of physics switches (cached).

    ``kind`` is a :data:`dnsdem.dem.contact.KINDS` code; the switches are closure constants, so
    numba removes the disabled branches. Every kernel is called as
    ``kernel(state, fluid, pairs, model, steps, next_id, events, force_avg, counters, threads)``
    with the tuples state = (x, v, Ω), fluid = (field (6, N, N, N), h, kernel code, kernel
    support, cell order, interpolate_every, isolated-flight code), pairs = (i, j, contact,
    hist), model = (contact coefficients, fluid coefficients, m, I, L), steps = (dt_p,
    dt_F/dt_p, dt_p/dt_C, t0, flag_gap, min_contact_steps), the event buffers of
    :func:`dnsdem.dem.events.event_buffers` and the counters (particle steps, free particle
    steps, collision particle sub-steps, collision pair sub-steps, agglomerate steps, isolated
    particle steps); it returns (events, error code, next id). ``settle_speed`` > 0 and
    ``soft_every`` switch on the rigid flights of settled agglomerates of the soft kinds
    (:func:`dnsdem.dem.soft_kernel.make_soft_step_kernel`).
    """
    if kind == C.KIND_STICK:
        return make_rigid_step_kernel(fluid_on, saffman, magnus)
    return make_soft_step_kernel(kind, lub, fluid_on, saffman, magnus, settle_speed, soft_every)


class DEMIntegrator:
    """The particle phase of dnsdem, advanced one fluid step at a time (module docstring).

    Parameters
    ----------
    contact : ContactModel; fluid : FluidForceModel, or None for no fluid forces
    box : L [L0]; dt_fluid : dt_F; dt_particle : dt_p; dt_collision : dt_C [T0]
        (dt_F/dt_p and dt_p/dt_C must be integers; dt_C is unused by ``"hit-and-stick"``,
        which also requires ``contact.lubrication.enabled`` false)
    kernel : interpolation kernel (``"roma3"``, ``"peskin4"``)
    v_max : bound on particle speeds for the search radius [U0]; skin : extra radius [L0]
    flag_gap : surface gap below which a pair is integrated with dt_C [L0]
        (default h_cut of the lubrication sub-model)
    min_contact_steps : minimum t_c(v_cn)/dt_C before :class:`IntegrationError`
    event_capacity : events per fluid step
    interpolate_every : interpolate u, ω and ∇u every this many particle steps (default 1,
        every step); in between, u(X) = u(X_ref) + ∇u(X_ref)·(X − X_ref) (the gradient of the
        same kernel interpolant) and ω is held. A particle moves ≤ v dt_F ≈ 0.03 Δx per fluid
        step, so the Taylor error is O(0.03²) of the variation of u over a cell.
    threads : threads of the per-particle loops (interpolation, fluid forces, free flight),
        capped by numba's pool (default: the whole pool); results do not depend on it.
    isolated_flight : ``"substeps"`` (default) or ``"exact"``: a particle with no pair in the
        neighbour list crosses the fluid step in the n_p particle steps, or in one step exact
        for linear drag (:func:`dnsdem.dem.particle_step.exact_flights`)
    settled_agglomerates : ``"soft"`` (default: every agglomerate sub-stepped with its contact
        laws) or ``"rigid"``: an agglomerate of soft contacts that nothing can reach within
        the fluid step and whose members move with its rigid motion to within
        ``settle_speed`` [U0] crosses the step as one rigid body, except on every
        ``soft_every``-th fluid step (:mod:`dnsdem.dem.settled`; needs ``isolated_flight =
        "exact"`` and a ``"jkr"`` or ``"elastic"`` contact); ``"auto"``: ``"rigid"`` where
        it applies, else ``"soft"`` (:func:`dnsdem.config.settled_stepping`; the attribute
        holds the stepping chosen)
    """

    def __init__(
        self,
        contact: C.ContactModel,
        fluid: FluidForceModel | None,
        *,
        box: float = 2.0 * math.pi,
        dt_fluid: float = 0.005,
        dt_particle: float = 2.5e-4,
        dt_collision: float = 6.25e-6,
        kernel: str = "roma3",
        v_max: float = 1.5,
        skin: float = 0.0,
        flag_gap: float | None = None,
        min_contact_steps: float = 20.0,
        event_capacity: int = 200_000,
        interpolate_every: int = 1,
        threads: int | None = None,
        isolated_flight: str = "substeps",
        settled_agglomerates: str = "soft",
        settle_speed: float = 1e-3,
        soft_every: int = 10,
    ) -> None:
        if not isinstance(contact, C.ContactModel):
            raise ValueError("contact must be a ContactModel")
        if fluid is not None and not isinstance(fluid, FluidForceModel):
            raise ValueError("fluid must be a FluidForceModel or None")
        if contact.kind == "hit-and-stick" and contact.lubrication.enabled:
            raise ValueError(
                "lubrication is not resolved by the 'hit-and-stick' contact kind (rigid "
                "agglomerates; the approach of a pair is not integrated): use "
                "Lubrication(enabled=False)"
            )
        self.contact = contact
        self.fluid = fluid
        self.box = positive("box", box)
        self.dt_fluid = positive("dt_fluid", dt_fluid)
        self.dt_particle = positive("dt_particle", dt_particle)
        self.dt_collision = positive("dt_collision", dt_collision)
        self.n_particle = _ratio("dt_fluid/dt_particle", self.dt_fluid, self.dt_particle)
        self.n_sub = _ratio("dt_particle/dt_collision", self.dt_particle, self.dt_collision)
        self.kernel = choice("kernel", kernel, KERNELS)
        self.v_max = positive("v_max", v_max)
        self.skin = float(skin)
        if self.skin < 0:
            raise ValueError("skin must be >= 0")
        h_cut = contact.lubrication.cutoff_ratio * contact.radius
        self.flag_gap = h_cut if flag_gap is None else positive("flag_gap", flag_gap)
        self.min_contact_steps = positive("min_contact_steps", min_contact_steps)
        self.event_capacity = int(event_capacity)
        if int(interpolate_every) != interpolate_every or interpolate_every < 1:
            raise ValueError(f"interpolate_every must be an integer >= 1, got {interpolate_every}")
        if self.n_particle % int(interpolate_every):
            raise ValueError("interpolate_every must divide dt_fluid/dt_particle")
        self.interpolate_every = int(interpolate_every)
        self.isolated_flight = choice("isolated_flight", isolated_flight, ISOLATED_FLIGHTS)
        self._flight = ISOLATED_FLIGHTS.index(self.isolated_flight)
        self.settled_agglomerates = settled_stepping(
            settled_agglomerates, contact.kind, self.isolated_flight
        )
        self.settle_speed = positive("settle_speed", settle_speed)
        if int(soft_every) != soft_every or soft_every < 1:
            raise ValueError(f"soft_every must be an integer >= 1, got {soft_every}")
        self.soft_every = int(soft_every)
        rigid_settled = self.settled_agglomerates == "rigid"
        pool = numba.config.NUMBA_NUM_THREADS
        if threads is not None and (int(threads) != threads or threads < 1):
            raise ValueError(f"threads must be an integer >= 1, got {threads}")
        self.threads = pool if threads is None else min(int(threads), pool)
        self.search_radius = (
            2.0 * contact.radius + self.flag_gap + 2.0 * self.v_max * self.dt_fluid + self.skin
        )
        self._pc = contact.pack()
        self._pf = fluid.pack() if fluid is not None else np.zeros(6)
        self._kernel = make_fluid_step_kernel(
            contact.kind_code,
            bool(contact.lubrication.enabled),
            fluid is not None,
            bool(fluid.saffman) if fluid is not None else False,
            bool(fluid.magnus) if fluid is not None else False,
            self.settle_speed if rigid_settled else 0.0,
            self.soft_every if rigid_settled else 1,
        )
        self.next_event_id = 0
        self.counters = StepCounters()
        self._check_bond_resolution()
        self._ev = event_buffers(self.event_capacity)
        self._cnt = np.zeros(6, np.int64)

    def _check_bond_resolution(self) -> None:
        c = self.contact
        if c.kind == "jkr":
            period = c.bond_period
            if period < self.min_contact_steps * self.dt_collision:
                raise ValueError(
                    f"dt_collision = {self.dt_collision:g} resolves the bond oscillation "
                    f"(period {period:.3g}) with fewer than {self.min_contact_steps:g} steps; "
                    "lower dt_collision or use stiffness_scale < 1"
                )

    def pairs(self, particles: ParticleState, previous: PairTable | None = None) -> PairTable:
        """The neighbour pairs of the current positions, with histories carried over."""
        return neighbour_table(particles, self.box, self.search_radius, self.counters, previous)

    def fluid_step(
        self,
        particles: ParticleState,
        pairs: PairTable,
        field: np.ndarray | None,
        t0: float,
        force_avg: np.ndarray | None = None,
    ) -> EventBatch:
        """Advance ``particles`` (in place) from t0 by dt_F with the frozen ``field``.

        Parameters
        ----------
        particles : state (modified); pairs : table from :meth:`pairs` (modified)
        field : (6, N, N, N) fluid velocity and vorticity on the nodes, or None without fluid
        t0 : time at the start [T0]
        force_avg : optional (n, 3) array to which the fluid force on each particle averaged
            over the step is added (for two-way coupling)

        Returns
        -------
        EventBatch of the contact events. Raises :class:`IntegrationError` on failure.
        """
        n = particles.n
        if self.fluid is not None:
            if field is None or field.ndim != 4 or field.shape[0] != 6:
                raise ValueError("field must have shape (6, N, N, N)")
            fld = np.ascontiguousarray(field, dtype=np.float64)
            code, sup = KERNELS[self.kernel]
            h = self.box / fld.shape[1]
        else:
            fld = np.zeros((6, 1, 1, 1))
            code, sup, h = 0, 3, 1.0
        fa = np.zeros((n, 3)) if force_avg is None else force_avg
        # visit the particles in grid-cell order in the interpolation (memory locality)
        order = cell_order(particles.position, h, fld.shape[1])
        ev = self._ev
        cnt = self._cnt
        cnt[:] = 0
        t_start = time.perf_counter()
        nev, err, nxt = self._kernel(
            (particles.position, particles.velocity, particles.angular_velocity),
            (fld, h, code, sup, order, self.interpolate_every, self._flight),
            (pairs.i, pairs.j, pairs.contact, pairs.hist),
            (self._pc, self._pf, self.contact.mass, self.contact.moment_of_inertia, self.box),
            (
                self.dt_particle,
                self.n_particle,
                self.n_sub,
                float(t0),
                self.flag_gap,
                self.min_contact_steps,
            ),
            self.next_event_id,
            ev,
            fa,
            cnt,
            self.threads,
        )
        self.counters.wall_kernel += time.perf_counter() - t_start
        self.next_event_id = int(nxt)
        c = self.counters
        c.particle_steps += int(cnt[0])
        c.free_particle_steps += int(cnt[1])
        c.collision_particle_substeps += int(cnt[2])
        c.collision_pair_substeps += int(cnt[3])
        c.agglomerate_steps += int(cnt[4])
        c.isolated_particle_steps += int(cnt[5])
        if err != ERR_OK:
            raise IntegrationError(
                f"{ERROR_TEXT[int(err)]} in the fluid step starting at t = {t0:g}"
            )
        batch = EventBatch.from_buffers(ev, nev)
        c.formations += int(np.sum(batch.kind == EVENT_FORMED))
        c.breaks += int(np.sum(batch.kind == EVENT_BROKEN))
        return batch


def neighbour_table(
    particles: ParticleState,
    box: float,
    search_radius: float,
    counters: StepCounters,
    previous: PairTable | None = None,
) -> PairTable:
    """The pairs closer than ``search_radius`` [L0] (cell lists), with the histories of
    ``previous``'s pairs in contact carried over; the search time is added to
    ``counters.wall_neighbors``."""
    t0 = time.perf_counter()
    i, j = pair_list(particles.position, box, search_radius)
    counters.wall_neighbors += time.perf_counter() - t0
    if previous is None:
        return PairTable.empty(i, j, particles.n)
    return previous.rebuild(i, j)


def _ratio(name: str, a: float, b: float) -> int:
    r = a / b
    k = round(r)
    if k < 1 or abs(r - k) > 1e-9 * r:
        raise ValueError(f"{name} must be a positive integer, got {r:g}")
    return int(k)
