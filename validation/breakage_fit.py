"""The breakage parameters of smolagg's PBE (:mod:`smolagg.pbe.breakage`) measured in a DNS-DEM run.

dnsdem logs every collision between agglomerates, whether it stuck and when a stuck bond
broke. A break is *collision-induced* when one of the bond's two particles collided with a
third particle (not a re-contact inside its agglomerate) within ``window`` before the break;
the others are *spontaneous*. Then

* breakage efficiency β = collision-induced breaks / hits on agglomerates, where every
  collision counts one hit for each partner of two or more primaries;
* bond failure rate S = spontaneous breaks / ∫ bonds dt [1/T0], with the bonds of a tree,
  Σ_A (A − 1) N(A), from the size distribution.

Both are counts over the whole run (0 … t_end); their Poisson errors are given beside them.
:func:`law_efficiencies` sets the a-priori law of :mod:`smolagg.breakage` beside the measured β.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smolagg.pbe.breakage import Breakage, collision_breakage_matrix
from smolagg.units import PAPER_UNITS
from validation.reference import ReferenceRun

#: A third particle's hit at most this long before a break makes it collision-induced [T0]
#: (0.3 % of primaries are hit in so short a time by chance at the paper's collision rate).
INDUCING_WINDOW = 0.05


@dataclass(frozen=True)
class BreakageTerm:
    """β and S [1/T0] for smolagg's breakage term."""

    efficiency: float
    bond_rate_T0: float = 0.0

    def breakage(self, collision_kernel: np.ndarray) -> Breakage:
        """smolagg's breakage term for the collision kernel Γ [m³/s] (without Θ), in SI."""
        return Breakage(
            collision_breakage_matrix(collision_kernel, self.efficiency),
            self.bond_rate_T0 / PAPER_UNITS.time,
        )


@dataclass(frozen=True)
class BreakageFit:
    """The measured breakage of one run."""

    efficiency: float
    efficiency_std: float
    bond_rate_T0: float
    bond_rate_std_T0: float
    induced_breaks: int
    spontaneous_breaks: int
    agglomerate_hits: int
    bond_time_T0: float

    @property
    def induced_share(self) -> float:
        """Share of the breaks that a third particle's hit caused."""
        total = self.induced_breaks + self.spontaneous_breaks
        return self.induced_breaks / total if total else float("nan")

    @property
    def term(self) -> BreakageTerm:
        """The measured β and S as smolagg's breakage term."""
        return BreakageTerm(self.efficiency, self.bond_rate_T0)

    def breakage(self, collision_kernel: np.ndarray) -> Breakage:
        """smolagg's breakage term for the collision kernel Γ [m³/s] (without Θ), in SI."""
        return self.term.breakage(collision_kernel)


def agglomerate_hit_speeds(collisions) -> np.ndarray:
    """Normal impact speeds of the hits on agglomerates [U0], one per partner of ≥ 2 primaries
    of every collision that is not a re-contact inside an agglomerate."""
    x = collisions[~collisions["intra"].to_numpy(dtype=bool, na_value=False)]
    # a touch reached by creeping against the lubrication film can log v_cn ≈ −1e-6 U0
    # (St_k = 0.72): a zero-speed impact
    v = np.maximum(x["v_cn"].to_numpy(dtype=float), 0.0)
    return np.concatenate([v[x["size_i"].to_numpy() >= 2], v[x["size_j"].to_numpy() >= 2]])


def law_efficiencies(run: ReferenceRun) -> dict[str, float]:
    """β of the a-priori law (:mod:`smolagg.breakage`) for the run: on its measured speeds of
    hits on agglomerates, and as the design call takes it without a DNS
    (:func:`smolagg.breakage.scene_breakage_efficiency`)."""
    from smolagg.breakage import breakage_probability, scene_breakage_efficiency
    from smolagg.collision import critical_velocity
    from validation.reference import smolagg_scene

    scene = smolagg_scene(run)
    v_c = float(critical_velocity(scene.particles))
    v = agglomerate_hit_speeds(run.collisions) * PAPER_UNITS.velocity
    measured = float(np.mean(breakage_probability(v, v_c))) if v.size else float("nan")
    return {"law_on_measured_speeds": measured, "law_apriori": scene_breakage_efficiency(scene)}


def induced_mask(collisions, window: float = INDUCING_WINDOW) -> np.ndarray:
    """For each stuck-then-broken bond of the collision log (rows of ``collisions`` with a
    ``t_break``): whether a third particle hit one of its two particles in
    (t_break − window, t_break]."""
    c = collisions
    intra = c["intra"].to_numpy(dtype=bool, na_value=False)
    hits = c[~intra]
    p = np.concatenate([hits["i"].to_numpy(), hits["j"].to_numpy()])
    q = np.concatenate([hits["j"].to_numpy(), hits["i"].to_numpy()])
    t = np.concatenate([hits["time"].to_numpy(), hits["time"].to_numpy()])
    order = np.lexsort((t, p))
    p, q, t = p[order], q[order], t[order]
    bonds = c[c["stuck"].to_numpy(dtype=bool, na_value=False) & ~intra]
    broken = bonds[bonds["t_break"].notna()]
    out = np.zeros(len(broken), dtype=bool)
    eps = 1e-9
    for k, (a, b, tb) in enumerate(broken[["i", "j", "t_break"]].to_numpy()):
        for me, partner in ((a, b), (b, a)):
            lo = np.searchsorted(p, me, side="left")
            hi = np.searchsorted(p, me, side="right")
            times = t[lo:hi]
            w0 = lo + np.searchsorted(times, tb - window, side="right")
            w1 = lo + np.searchsorted(times, tb + eps, side="right")
            if np.any(q[w0:w1] != partner):
                out[k] = True
                break
    return out


def bond_time(run: ReferenceRun) -> float:
    """∫ Σ_A (A − 1) N(A) dt over the run [bond·T0] (trapezoid over the output times)."""
    sd = run.size_distribution
    bonds = ((sd["size"] - 1) * sd["count"]).groupby(sd["time"]).sum().sort_index()
    return float(np.trapezoid(bonds.to_numpy(dtype=float), bonds.index.to_numpy(dtype=float)))


def fit_breakage(run: ReferenceRun, window: float = INDUCING_WINDOW) -> BreakageFit:
    """β and S of :mod:`smolagg.pbe.breakage` from the run's collision log."""
    c = run.collisions
    induced = induced_mask(c, window)
    n_induced = int(induced.sum())
    n_spont = int(induced.size - n_induced)
    hits = int(agglomerate_hit_speeds(c).size)
    exposure = bond_time(run)
    beta = n_induced / hits if hits else 0.0
    rate = n_spont / exposure if exposure > 0 else 0.0
    return BreakageFit(
        efficiency=beta,
        efficiency_std=np.sqrt(max(n_induced, 1)) / hits if hits else float("nan"),
        bond_rate_T0=rate,
        bond_rate_std_T0=np.sqrt(max(n_spont, 1)) / exposure if exposure > 0 else float("nan"),
        induced_breaks=n_induced,
        spontaneous_breaks=n_spont,
        agglomerate_hits=hits,
        bond_time_T0=exposure,
    )
