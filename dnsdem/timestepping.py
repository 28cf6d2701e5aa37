"""Time integration of the fluid: integrating-factor AB2 (the paper's scheme) and RK4.

AB2 with the viscous term exact (``docs/dem-models.md``, fluid phase), with
N̂ = P·[F{u×ω} + f̂_F + f̂_P] and E = exp(−ν|k|²Δt):

    û^{n+1} = E û^n + (Δt/2)(3 E N̂^n − E² N̂^{n−1}).

First step (no N̂^{−1}): forward Euler with the same factor, û^1 = E(û^0 + Δt N̂^0).
The forcing coefficient A^n is evaluated from (q, q_f, ε) of û^n and Π_p^n, so f̂_F^n = A^n û^n
enters N̂^n like every other explicit term.

RK4 is the classical four-stage scheme on the full right-hand side (viscous term explicit);
it is the reference scheme of the tests (Taylor–Green).

One AB2 step is 6 c2r + 3 r2c FFTs and two fused passes (:mod:`dnsdem.kernels`): the cross
product in physical space, and the update that also writes the next step's (û, ω̂).
"""

from __future__ import annotations

import logging
import math
import time as _time
from dataclasses import dataclass

import numba
import numpy as np

from dnsdem import kernels
from dnsdem.fft import SpectralPlan, make_plan
from dnsdem.grid import SpectralGrid
from dnsdem.initial import random_solenoidal
from dnsdem.navier_stokes import FluidConfig, NavierStokes

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StepRecord:
    """What the last step used: forcing coefficient A, particle power Π_p, the budget of û^n
    (q, q_f, ε) and the CFL number max(|u|+|v|+|w|)Δt/Δx of u^n."""

    A: float
    particle_power: float
    q: float
    q_forced: float
    eps: float
    cfl: float


class FluidSolver:
    """Forced (or decaying) incompressible turbulence on the (2π)³ box.

    Parameters
    ----------
    config : FluidConfig
        Case parameters.
    plan : SpectralPlan, optional
        FFT plan of size ``config.N``; built with :func:`dnsdem.fft.make_plan` if omitted.
    threads : int
        Threads of the FFTs and the numba kernels (used when ``plan`` is omitted).
    backend, planner_effort, wisdom_dir
        Passed to :func:`dnsdem.fft.make_plan`.

    Attributes
    ----------
    uh : ndarray
        Velocity spectrum û^n, shape ``plan.spectral_shape`` with 3 components.
    nprev : ndarray
        N̂^{n−1} (AB2 history).
    step_count : int
        Steps taken n; the time is n·Δt.
    """

    def __init__(
        self,
        config: FluidConfig,
        plan: SpectralPlan | None = None,
        threads: int = 1,
        backend: str = "pyfftw",
        planner_effort: str = "FFTW_MEASURE",
        wisdom_dir=None,
    ) -> None:
        self.config = config
        if plan is None:
            plan = make_plan(config.N, threads, backend, planner_effort, wisdom_dir)
        elif plan.N != config.N:
            raise ValueError(f"plan.N = {plan.N} does not match config.N = {config.N}")
        self.plan = plan
        numba.set_num_threads(max(1, min(plan.threads, numba.config.NUMBA_NUM_THREADS)))
        self.grid = SpectralGrid.from_plan(plan, config.dealias)
        self.ns = NavierStokes(plan, self.grid, config.nu)
        self.ex, self.ey, self.ez = self.grid.integrating_factors(config.nu, config.dt)
        self.kf2 = config.forcing.kf2 if config.forcing is not None else 0.0
        self.uh = plan.zeros_spectral(3)
        self.nprev = plan.zeros_spectral(3)
        self.step_count = 0
        self.first = True
        self.energies = (0.0, 0.0, 0.0)
        self.last: StepRecord | None = None
        self._spec6_ready = False
        self._begun = False
        self._rk = None

    # --- state -----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """t = n Δt [T0]."""
        return self.step_count * self.config.dt

    def initialize_random(self) -> None:
        """Seeded random solenoidal field with the configured spectrum and energy; n = 0."""
        c = self.config
        uh = random_solenoidal(self.plan, self.grid, c.initial_energy, c.k_peak, c.seed)
        self.set_spectrum(uh)

    def set_spectrum(self, uh: np.ndarray, step: int = 0) -> None:
        """Start from û (projected and dealiased on entry); restarts AB2 with an Euler step."""
        from dnsdem.initial import project

        self.uh[...] = uh
        project(self.grid, self.uh)
        self.nprev[...] = 0.0
        self.step_count = int(step)
        self.first = True
        self.energies = self.ns.energies(self.uh, self.kf2)
        self._spec6_ready = False
        self._begun = False

    def restore(
        self,
        uh: np.ndarray,
        nprev: np.ndarray,
        step: int,
        first: bool,
        energies: tuple[float, float, float],
    ) -> None:
        """Restore an exact solver state (from a checkpoint): bit-identical continuation."""
        self.uh[...] = uh
        self.nprev[...] = nprev
        self.step_count = int(step)
        self.first = bool(first)
        self.energies = tuple(float(e) for e in energies)
        self._spec6_ready = False
        self._begun = False

    def velocity(self, out: np.ndarray | None = None) -> np.ndarray:
        """Physical velocity u^n on the nodes x_j = 2πj/N, shape (3, N, N, N)."""
        return self.plan.backward(self.uh, out)

    # --- stepping --------------------------------------------------------------------------
    def _forcing_coefficient(self, power: float) -> float:
        f = self.config.forcing
        if f is None:
            return 0.0
        q, qf, ens = self.energies
        return f.coefficient(2.0 * self.config.nu * ens, power, q, qf)

    def step(self, f_P: np.ndarray | None = None) -> StepRecord:
        """Advance one Δt. ``f_P``: particle force per unit mass on the nodes, (3, N, N, N),
        held over the step (its mean is removed; it is projected and dealiased).

        Equivalent to :meth:`begin_step` followed by :meth:`finish_step`."""
        self.begin_step()
        return self.finish_step(f_P)

    def begin_step(self) -> np.ndarray:
        """First half of a step: physical (u^n, ω^n) on the nodes, shape (6, N, N, N).

        The returned array is the solver's work buffer: read it (interpolate to particles,
        compute f_P^n) but do not write it, then call :meth:`finish_step`. It stays valid
        until the next :meth:`begin_step`. This is the coupling point of the DEM
        (``docs/dem-models.md``, coupling): f_P^n computed from u^n enters N̂^n."""
        if self._begun:
            return self.ns.real6
        if self.config.scheme == "ab2":
            if not self._spec6_ready:
                self.ns.load_velocity_vorticity(self.uh)
            self.plan.backward_band(self.ns.spec6, self.ns.real6, self.grid.band)
            self._spec6_ready = False
        else:
            self.ns.load_velocity_vorticity(self.uh)
            self.plan.backward_band(self.ns.spec6, self.ns.real6, self.grid.band)
        self._begun = True
        return self.ns.real6

    def finish_step(self, f_P: np.ndarray | None = None) -> StepRecord:
        """Second half of a step with the particle force ``f_P`` (or None); returns the record."""
        if not self._begun:
            self.begin_step()
        self._begun = False
        if self.config.scheme == "ab2":
            rec = self._step_ab2(f_P)
        else:
            rec = self._step_rk4(f_P)
        self.last = rec
        return rec

    def advance(self, nsteps: int, f_P: np.ndarray | None = None) -> StepRecord | None:
        """Take ``nsteps`` steps with the same ``f_P``; returns the last record."""
        for _ in range(int(nsteps)):
            self.step(f_P)
        return self.last

    def _step_ab2(self, f_P):
        ns, g, c = self.ns, self.grid, self.config
        nl, power, umax = ns.cross_and_forward(f_P)
        q, qf, ens = self.energies
        A = self._forcing_coefficient(power)
        kernels.ab2_update(
            self.uh,
            nl,
            self.nprev,
            g.kx,
            g.ky,
            g.kz,
            g.keep_x,
            g.keep_y,
            g.keep_z,
            g.k2max,
            self.ex,
            self.ey,
            self.ez,
            g.wz,
            self.plan.forward_scale,
            A,
            self.kf2,
            c.dt,
            self.first,
            ns.spec6,
            ns.spec_partial,
        )
        tot = self.plan.allreduce_sum(kernels.reduce_partial(ns.spec_partial))
        self.energies = (float(tot[0]), float(tot[1]), float(tot[2]))
        self._spec6_ready = True
        self.first = False
        self.step_count += 1
        return StepRecord(A, power, q, qf, 2.0 * c.nu * ens, umax * c.dt / g.dx)

    def _step_rk4(self, f_P):
        ns, c = self.ns, self.config
        if self._rk is None:
            self._rk = tuple(self.plan.empty_spectral(3) for _ in range(3))
        u0, acc, kk = self._rk
        u0[...] = self.uh
        dt = c.dt
        rec = None
        stage = self.uh
        for s, (a_in, b_out) in enumerate(((0.5, 1.0), (0.5, 2.0), (1.0, 2.0), (0.0, 1.0))):
            q, qf, ens = ns.energies(stage, self.kf2)
            if s == 0:
                self.energies = (q, qf, ens)
            A = 0.0
            if c.forcing is not None:
                eps_s = 2.0 * c.nu * ens

                def A(power, q=q, qf=qf, eps_s=eps_s):
                    return c.forcing.coefficient(eps_s, power, q, qf)

            A, power, umax = ns.rhs(stage, kk, A, self.kf2, f_P)
            if s == 0:
                rec = StepRecord(A, power, q, qf, 2.0 * c.nu * ens, umax * dt / self.grid.dx)
                acc[...] = kk
            else:
                acc += b_out * kk
            if s < 3:
                np.multiply(kk, a_in * dt, out=self.uh)
                self.uh += u0
                stage = self.uh
        np.multiply(acc, dt / 6.0, out=self.uh)
        self.uh += u0
        self.energies = ns.energies(self.uh, self.kf2)
        self._spec6_ready = False
        self.first = False
        self.step_count += 1
        return rec


def run_for(solver: FluidSolver, T: float) -> float:
    """Advance to time ≥ T in whole steps; returns the wall time [s]."""
    n = math.floor(T / solver.config.dt + 0.5)
    t0 = _time.perf_counter()
    solver.advance(n - solver.step_count)
    return _time.perf_counter() - t0
