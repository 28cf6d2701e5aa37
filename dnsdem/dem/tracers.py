"""Fluid tracers counted as ghosts: the St_k → 0 limit of the particle phase
(``docs/dem-models.md``, tracers).

A tracer has no inertia: it moves with the fluid, dX/dt = u(X). Over one fluid step the field
is frozen, so the step is the explicit midpoint rule

    X* = X + (dt_F/2) u(X),   X ← X + dt_F u(X*),

and at the end v = u(X), Ω = ω(X)/2 (for the pair statistics). Tracers exert no force on the
fluid (one-way coupling) and pass through each other: a pair whose centre distance falls below
2r_p is logged as a collision (``EVENT_FORMED``, with the approach speed δ̇ = −(v_j − v_i)·n̂
at the end of the step) and its separation as ``EVENT_BROKEN``, exactly as the ghost contact
kind of the inertial particles, but resolved once per fluid step. In the paper's scene a pair
at contact moves by ~1 % of 2r_p relative to each other per fluid step, so the count is that of
a continuous crossing to that accuracy.

The collision rate of tracers is the Saffman–Turner kernel Γ0 = (8πε/(15ν))^{1/2}(2r_p)³ in the
limit 2r_p ≪ η (seed Sec. III.A): the tracer scene checks Γ/Γ0 = 1 in the DNS. In a uniform
shear u = S y x̂ the same count gives Smoluchowski's (4/3)|S|(2r_p)³ (tested).
"""

from __future__ import annotations

import math
import time

import numpy as np

from dnsdem.dem.events import EVENT_BROKEN, EVENT_FORMED, EventBatch
from dnsdem.dem.integrator import IntegrationError, StepCounters, neighbour_table
from dnsdem.dem.state import H_EVENT, H_T_START, H_VCN, PairTable, ParticleState
from dnsdem.interpolation import KERNELS, interpolate
from smolagg._checks import choice, positive

__all__ = ["TracerIntegrator"]


class TracerIntegrator:
    """Tracers of radius r_p advanced one fluid step at a time (module docstring).

    The interface is that of :class:`dnsdem.dem.integrator.DEMIntegrator` (``pairs``,
    ``fluid_step``, ``counters``, ``next_event_id``), so :class:`dnsdem.dem.simulation.
    Simulation` runs either.

    Parameters
    ----------
    radius : r_p [L0] (the collision distance is 2r_p); box : L [L0]; dt_fluid : dt_F [T0]
    kernel : interpolation kernel (``"roma3"``, ``"peskin4"``)
    v_max : bound on the fluid speed for the search radius 2r_p + 2 v_max dt_F [U0]; a faster
        tracer stops the run with :class:`IntegrationError`
    """

    def __init__(
        self,
        radius: float,
        *,
        box: float = 2.0 * math.pi,
        dt_fluid: float = 0.005,
        kernel: str = "roma3",
        v_max: float = 1.5,
    ) -> None:
        self.radius = positive("radius", radius)
        self.box = positive("box", box)
        self.dt_fluid = positive("dt_fluid", dt_fluid)
        self.kernel = choice("kernel", kernel, KERNELS)
        self.v_max = positive("v_max", v_max)
        self.search_radius = 2.0 * self.radius + 2.0 * self.v_max * self.dt_fluid
        if self.search_radius >= 0.5 * self.box:
            raise ValueError(
                f"2 radius + 2 v_max dt_fluid = {self.search_radius:g} must be below box/2"
            )
        self.next_event_id = 0
        self.counters = StepCounters()

    def pairs(self, particles: ParticleState, previous: PairTable | None = None) -> PairTable:
        """The neighbour pairs of the current positions, with the overlaps carried over."""
        return neighbour_table(particles, self.box, self.search_radius, self.counters, previous)

    def _velocity(self, field: np.ndarray, x: np.ndarray) -> np.ndarray:
        return interpolate(field[:3], x, box=self.box, kernel=self.kernel)

    def fluid_step(
        self,
        particles: ParticleState,
        pairs: PairTable,
        field: np.ndarray,
        t0: float,
        force_avg: np.ndarray | None = None,
    ) -> EventBatch:
        """Advance the tracers (in place) from t0 by dt_F in the frozen ``field``
        ((6, N, N, N): u, ω on the nodes) and return the overlap events; ``force_avg`` is
        accepted for the common interface and left untouched (tracers exert no force)."""
        if field is None or field.ndim != 4 or field.shape[0] != 6:
            raise ValueError("field must have shape (6, N, N, N)")
        t_start = time.perf_counter()
        fld = np.ascontiguousarray(field, dtype=np.float64)
        dt = self.dt_fluid
        x = particles.position
        u_mid = self._velocity(fld, x + 0.5 * dt * self._velocity(fld, x))
        x_new = np.mod(x + dt * u_mid, self.box)
        uo = interpolate(fld, x_new, box=self.box, kernel=self.kernel)
        speed = np.sqrt(np.max(np.sum(uo[:, :3] ** 2, axis=1), initial=0.0))
        if not np.isfinite(speed):
            raise IntegrationError(f"a tracer position became NaN/inf at t = {t0:g}")
        if speed > self.v_max:
            raise IntegrationError(
                f"a tracer moves at {speed:.3g} > v_max = {self.v_max:g} at t = {t0:g}: raise "
                "v_max (the search radius would miss pairs)"
            )
        x[:] = x_new
        particles.velocity[:] = uo[:, :3]
        particles.angular_velocity[:] = 0.5 * uo[:, 3:]
        batch = self._overlap_events(particles, pairs, t0 + dt)
        c = self.counters
        c.particle_steps += particles.n
        c.free_particle_steps += particles.n
        c.isolated_particle_steps += particles.n
        c.formations += int(np.sum(batch.kind == EVENT_FORMED))
        c.breaks += int(np.sum(batch.kind == EVENT_BROKEN))
        c.wall_kernel += time.perf_counter() - t_start
        return batch

    def _overlap_events(self, particles: ParticleState, pairs: PairTable, t: float) -> EventBatch:
        x, v = particles.position, particles.velocity
        d = x[pairs.j] - x[pairs.i]
        d -= self.box * np.floor(d / self.box + 0.5)
        dist = np.sqrt(np.sum(d * d, axis=1))
        overlap = dist < 2.0 * self.radius
        was = pairs.contact != 0
        formed = np.nonzero(overlap & ~was)[0]
        broken = np.nonzero(~overlap & was)[0]
        n_hat = d[formed] / np.maximum(dist[formed], 1e-300)[:, None]
        approach = -np.sum((v[pairs.j[formed]] - v[pairs.i[formed]]) * n_hat, axis=1)
        ids = self.next_event_id + np.arange(formed.size)
        self.next_event_id += int(formed.size)
        pairs.hist[formed, H_EVENT] = ids
        pairs.hist[formed, H_VCN] = approach
        pairs.hist[formed, H_T_START] = t
        pairs.contact[formed] = 1
        pairs.contact[broken] = 0
        k = np.concatenate([formed, broken])
        kind = np.concatenate(
            [np.full(formed.size, EVENT_FORMED), np.full(broken.size, EVENT_BROKEN)]
        )
        vcn = np.concatenate([approach, np.full(broken.size, math.nan)])
        eid = pairs.hist[k, H_EVENT].astype(np.int64)
        order = np.argsort(k, kind="stable")  # pair order, as the compiled kernels log them
        k, kind, vcn, eid = k[order], kind[order], vcn[order], eid[order]
        return EventBatch(
            np.full(k.size, t), pairs.i[k], pairs.j[k], kind.astype(np.int64), vcn, eid
        )
