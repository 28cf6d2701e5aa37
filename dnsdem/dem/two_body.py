"""Two particles interacting only through the pair law (no fluid, no box): the analytic twins.

:func:`simulate_pair` integrates two spheres with the DEM's own compiled pair law
(:func:`dnsdem.dem.contact_laws.pair_interaction`) by symplectic Euler — (v, Ω) from the forces
at the step start, then x — so head-on, sliding, rolling and twisting cases can be checked
against closed forms and against :mod:`smolagg.collision`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from dnsdem.dem.contact import ContactModel
from dnsdem.dem.contact_laws import pair_interaction
from dnsdem.dem.events import EVENT_BROKEN, EVENT_FORMED
from dnsdem.dem.state import H_VCN, HIST_SIZE
from smolagg._checks import positive
from smolagg._jit import JIT, cache_key

__all__ = ["TwoBodyResult", "simulate_pair"]


@functools.cache
def _two_body_kernel():
    # compiled on first use; the cache key ties the cached code to the inlined pair law
    key = cache_key()

    @numba.njit(**JIT)
    def kernel(kind, lub, p, x, v, w, mass, inertia, dt, n_steps, stop_after_break):
        if key < 0:  # never: ties the cached kernel to the package sources
            return 0, 0, math.nan, math.nan, math.nan, 0, np.int8(0)
        return _two_body(kind, lub, p, x, v, w, mass, inertia, dt, n_steps, stop_after_break)

    return kernel


@numba.extending.register_jitable
def _two_body(kind, lub, p, x, v, w, mass, inertia, dt, n_steps, stop_after_break):
    contact = np.zeros(1, np.int8)
    hist = np.zeros((1, HIST_SIZE))
    force = np.zeros((2, 3))
    torque = np.zeros((2, 3))
    n_formed = 0
    n_broken = 0
    v_cn = math.nan
    t_form = math.nan
    t_break = math.nan
    steps = 0
    for s in range(n_steps):
        force[:, :] = 0.0
        torque[:, :] = 0.0
        t = s * dt
        ev = pair_interaction(
            kind,
            lub,
            p,
            0,
            1,
            x[1, 0] - x[0, 0],
            x[1, 1] - x[0, 1],
            x[1, 2] - x[0, 2],
            v,
            w,
            contact,
            hist,
            0,
            dt,
            t,
            force,
            torque,
        )
        if ev == EVENT_FORMED:
            n_formed += 1
            if n_formed == 1:
                v_cn = hist[0, H_VCN]
                t_form = t
        elif ev == EVENT_BROKEN:
            n_broken += 1
            t_break = t
        for q in range(2):
            for c in range(3):
                v[q, c] += dt * force[q, c] / mass
                w[q, c] += dt * torque[q, c] / inertia
                x[q, c] += dt * v[q, c]
        steps = s + 1
        if stop_after_break and n_broken > 0:
            break
    return n_formed, n_broken, v_cn, t_form, t_break, steps, contact[0]


@dataclass(frozen=True)
class TwoBodyResult:
    """End state of :func:`simulate_pair` (paper units).

    Attributes
    ----------
    position, velocity, angular_velocity : (2, 3) at the end
    in_contact : contact flag at the end; n_formed, n_broken : contact events
    impact_velocity : δ̇ at the first contact formation [U0]; t_formed, t_broken [T0]
    n_steps : steps taken
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    in_contact: bool
    n_formed: int
    n_broken: int
    impact_velocity: float
    t_formed: float
    t_broken: float
    n_steps: int


def simulate_pair(
    model: ContactModel,
    position: np.ndarray,
    velocity: np.ndarray,
    angular_velocity: np.ndarray | None = None,
    *,
    dt: float,
    n_steps: int,
    stop_after_break: bool = True,
) -> TwoBodyResult:
    """Integrate two particles interacting only through ``model`` (no fluid, no box).

    Symplectic Euler with step ``dt`` [T0] for at most ``n_steps`` steps; stops after the first
    contact break if ``stop_after_break``. Arrays are (2, 3) and are not modified.
    """
    dt = positive("dt", dt)
    if int(n_steps) != n_steps or n_steps < 1:
        raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
    x = np.array(position, dtype=np.float64, copy=True)
    v = np.array(velocity, dtype=np.float64, copy=True)
    w = np.zeros((2, 3)) if angular_velocity is None else np.array(angular_velocity, float)
    if x.shape != (2, 3) or v.shape != (2, 3) or w.shape != (2, 3):
        raise ValueError("position, velocity and angular_velocity must have shape (2, 3)")
    r = _two_body_kernel()(
        model.kind_code,
        model.lubrication.enabled,
        model.pack(),
        x,
        v,
        w,
        model.mass,
        model.moment_of_inertia,
        dt,
        int(n_steps),
        bool(stop_after_break),
    )
    return TwoBodyResult(x, v, w, bool(r[6]), int(r[0]), int(r[1]), r[2], r[3], r[4], int(r[5]))
