"""Collision event log and collision statistics (seed Sec. III.A, Eqs. 9, 20;
``docs/dem-models.md``, collision statistics).

A collision is a contact-formation event between two primary particles (δ crossing to ≥ 0 for a
pair without an active contact), including particles already in other agglomerates. Each is
logged with its time, pair, normal impact velocity v_cn, the sizes of the two agglomerates just
before, and whether the pair already belonged to one agglomerate (a re-contact after
restructuring: recorded, and by default not counted in Γ). A collision "stuck" if its contact
was still active at the end or lasted longer than ``stick_time``.

Γ(t) = 2ṅ_c/n0², with ṅ_c the collisions per unit volume and time; Γ0 = (8πε/(15ν))^{1/2}(2r_p)³
(Saffman–Turner). Ad_n = γ/(ρ_p⟨v_cn⟩²r_p) (seed Eq. 20).

For ghost or non-adhesive particles :func:`contact_pair_statistics` measures the radial
distribution function at contact g(R) and the mean radial relative speed ⟨|w_r|⟩ at R = 2r_p.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from dnsdem.dem.components import component_labels, find, link
from dnsdem.dem.events import EVENT_FORMED, EventBatch
from smolagg._checks import positive
from smolagg.kernels import saffman_turner

__all__ = [
    "CollisionLog",
    "PairStatistics",
    "collision_kernel",
    "contact_pair_statistics",
    "saffman_turner_kernel",
]


def saffman_turner_kernel(dissipation_rate: float, viscosity: float, radius: float) -> float:
    """Γ0 = (8πε/(15ν))^{1/2}(2r_p)³ [L0³/T0] of identical spheres; ε [L0²/T0³], ν [L0²/T0],
    r_p [L0] (:func:`smolagg.kernels.saffman_turner` with the collision radius 2r_p)."""
    eps = positive("dissipation_rate", dissipation_rate)
    nu = positive("viscosity", viscosity)
    r = positive("radius", radius)
    return float(saffman_turner(2.0 * r, eps, nu))


def collision_kernel(
    times: np.ndarray, n_particles: int, volume: float, edges: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Γ = 2ṅ_c/n0² in time bins: (bin centres, Γ) with ṅ_c = counts/(Δt V), n0 = N/V."""
    counts, e = np.histogram(np.asarray(times, dtype=float), bins=np.asarray(edges, float))
    dt = np.diff(e)
    n0 = n_particles / volume
    gamma = 2.0 * counts / (dt * volume) / n0**2
    return 0.5 * (e[1:] + e[:-1]), gamma


@dataclass
class CollisionLog:
    """Accumulates the contact events of a run.

    Parameters
    ----------
    n_particles : N; stick_time : a collision whose contact lasted longer is "stuck" [T0]
    """

    n_particles: int
    stick_time: float = 0.01
    _form: list = field(default_factory=list, repr=False)
    _break: list = field(default_factory=list, repr=False)

    def add(self, batch: EventBatch, bonds_i: np.ndarray, bonds_j: np.ndarray) -> None:
        """Log one fluid step's events; (bonds_i, bonds_j) are the pairs in contact at the
        start of that step (for the agglomerate sizes before each collision)."""
        if len(batch) == 0:
            return
        formed = batch.kind == EVENT_FORMED
        if np.any(formed):
            # agglomerates at the step start, merged collision by collision (sizes at the roots)
            labels = component_labels(self.n_particles, bonds_i, bonds_j)
            size = np.bincount(labels)
            parent = np.arange(size.size)
        for k in range(len(batch)):
            if batch.kind[k] == EVENT_FORMED:
                i, j = int(batch.i[k]), int(batch.j[k])
                ri, rj = find(parent, int(labels[i])), find(parent, int(labels[j]))
                self._form.append(
                    (
                        int(batch.event_id[k]),
                        float(batch.time[k]),
                        i,
                        j,
                        float(batch.normal_velocity[k]),
                        int(size[ri]),
                        int(size[rj]),
                        ri == rj,
                    )
                )
                if ri != rj:
                    size[link(parent, ri, rj)] = size[ri] + size[rj]
            else:
                self._break.append((int(batch.event_id[k]), float(batch.time[k])))

    def __len__(self) -> int:
        return len(self._form)

    def table(self, t_end: float | None = None) -> pd.DataFrame:
        """One row per collision: event_id, time, i, j, v_cn, size_i, size_j (agglomerate sizes
        before), intra (re-contact inside one agglomerate), t_break (NaN while in contact),
        duration, stuck."""
        cols = ["event_id", "time", "i", "j", "v_cn", "size_i", "size_j", "intra"]
        df = pd.DataFrame(self._form, columns=cols)
        df = df.astype({"event_id": "int64", "i": "int64", "j": "int64", "intra": "bool"})
        br = pd.DataFrame(self._break, columns=["event_id", "t_break"])
        br = br.groupby("event_id", as_index=False)["t_break"].min()
        df = df.merge(br, on="event_id", how="left")
        df["duration"] = df["t_break"] - df["time"]
        df["stuck"] = (df["t_break"].isna() | (df["duration"] > self.stick_time)).astype("boolean")
        if t_end is not None:
            recent = df["t_break"].isna() & (t_end - df["time"] < self.stick_time)
            df.loc[recent, "stuck"] = pd.NA
        return df

    def summary(
        self,
        t_start: float,
        t_end: float,
        volume: float,
        gamma0: float,
        *,
        include_intra: bool = False,
        surface_energy: float | None = None,
        density: float | None = None,
        radius: float | None = None,
        t_now: float | None = None,
    ) -> dict[str, float]:
        """Γ/Γ0 over [t_start, t_end), ⟨v_cn⟩, sticking fraction, Ad_n (if γ, ρ_p, r_p given).

        ``t_now`` (the current time of the run) leaves unbroken contacts younger than
        ``stick_time`` undecided in the sticking fraction."""
        df = self.table(t_now)
        sel = (df["time"] >= t_start) & (df["time"] < t_end)
        if not include_intra:
            sel &= ~df["intra"]
        d = df[sel]
        n0 = self.n_particles / volume
        gamma = 2.0 * len(d) / ((t_end - t_start) * volume) / n0**2
        vmean = float(d["v_cn"].mean()) if len(d) else math.nan
        decided = d["stuck"].dropna()
        out = {
            "collisions": float(len(d)),
            "gamma": gamma,
            "gamma_over_gamma0": gamma / gamma0,
            "mean_v_cn": vmean,
            "sticking_fraction": float(decided.astype(bool).mean()) if len(decided) else math.nan,
            "intra_recontacts": float(df["intra"][(df["time"] >= t_start)].sum()),
        }
        if surface_energy is not None and density is not None and radius is not None:
            out["Ad_n"] = surface_energy / (density * vmean**2 * radius)
        return out


@dataclass(frozen=True)
class PairStatistics:
    """Pair statistics at contact: g(R) and ⟨|w_r|⟩ at R = 2r_p, from one snapshot.

    Attributes
    ----------
    radial_distribution : g(R) [-]; mean_radial_speed : ⟨|w_r|⟩ [U0]; n_pairs : pairs in the
    shell R ≤ r < R(1 + shell); shell : relative shell width
    """

    radial_distribution: float
    mean_radial_speed: float
    n_pairs: int
    shell: float


def contact_pair_statistics(
    positions: np.ndarray,
    velocities: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    box: float,
    radius: float,
    shell: float = 0.1,
) -> PairStatistics:
    """g(R) and ⟨|w_r|⟩ in the shell 2r_p ≤ r < 2r_p(1 + shell), from candidate pairs (i, j)
    that include all pairs closer than 2r_p(1 + shell) (e.g. the neighbour list). Ghost
    particles may overlap (r < 2r_p): those pairs are outside the shell."""
    x = np.asarray(positions, dtype=float)
    v = np.asarray(velocities, dtype=float)
    d = x[j] - x[i]
    d -= box * np.floor(d / box + 0.5)
    r = np.sqrt(np.sum(d * d, axis=1))
    rc = 2.0 * radius
    sel = (r >= rc) & (r < rc * (1.0 + shell))
    n = x.shape[0]
    vol_shell = 4.0 / 3.0 * math.pi * rc**3 * ((1.0 + shell) ** 3 - 1.0)
    expected = 0.5 * n * (n - 1) * vol_shell / box**3
    wr = np.abs(np.sum((v[j[sel]] - v[i[sel]]) * d[sel], axis=1) / r[sel])
    return PairStatistics(
        radial_distribution=float(sel.sum() / expected),
        mean_radial_speed=float(wr.mean()) if wr.size else math.nan,
        n_pairs=int(sel.sum()),
        shell=float(shell),
    )
