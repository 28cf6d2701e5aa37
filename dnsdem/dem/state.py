"""Structure-of-arrays particle state and per-pair contact history (``docs/dem-models.md``).

* :class:`ParticleState`: positions X (n, 3), velocities v (n, 3), angular velocities Ω (n, 3),
  in the paper's units (length L0, velocity U0).
* :class:`PairTable`: the neighbour pairs (i < j, sorted by the key i·n + j) of the current
  fluid step, with the history of each pair: whether the pair is in contact, the sliding spring
  ξ_s (3), the twisting angle θ_T, the rolling spring ξ_R (3), the warm start s = â^{1/2} of the
  JKR inversion, the contact start time, v_cn at contact formation and the id of its collision
  event. When the list is rebuilt, :meth:`PairTable.rebuild` carries the histories of pairs in
  contact over to the new list.
* :func:`random_positions`: seeded, non-overlapping uniform positions in the periodic box.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from dnsdem.dem.neighbors import pair_keys
from smolagg._checks import non_negative, positive

__all__ = [
    "HIST_SIZE",
    "H_EVENT",
    "H_MECHANICS",
    "H_S_HAT",
    "H_THETA_T",
    "H_T_START",
    "H_VCN",
    "H_XI_R",
    "H_XI_S",
    "PairTable",
    "ParticleState",
    "minimum_image",
    "random_positions",
]

#: Columns of :attr:`PairTable.hist`, each owned by one sub-model of
#: :mod:`dnsdem.dem.contact_laws`: sliding spring ξ_s (0:3), twisting angle θ_T (3), rolling
#: spring ξ_R (4:7), JKR warm start s = â^{1/2} (7); then the contact's record: start time (8),
#: v_cn (9), collision event id (10; −1 if none).
H_XI_S, H_THETA_T, H_XI_R, H_S_HAT, H_T_START, H_VCN, H_EVENT = 0, 3, 4, 7, 8, 9, 10
#: The sub-models' columns 0 … H_MECHANICS − 1, reset when a contact forms.
H_MECHANICS = H_T_START
HIST_SIZE = 11


def minimum_image(d: np.ndarray, box: float) -> np.ndarray:
    """Minimum-image displacement(s) d − L·round(d/L) [length] in a periodic box L."""
    return d - box * np.floor(np.asarray(d) / box + 0.5)


@dataclass
class ParticleState:
    """Positions, velocities and angular velocities of n particles (float64 arrays (n, 3)).

    Attributes
    ----------
    position : X [L0] (kept wrapped into [0, L) by the integrator)
    velocity : v [U0]
    angular_velocity : Ω [U0/L0]
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            a = np.ascontiguousarray(getattr(self, f.name), dtype=np.float64)
            if a.ndim != 2 or a.shape[1] != 3:
                raise ValueError(f"{f.name} must have shape (n, 3), got {a.shape}")
            setattr(self, f.name, a)
        n = self.position.shape[0]
        if self.velocity.shape[0] != n or self.angular_velocity.shape[0] != n:
            raise ValueError("position, velocity and angular_velocity must have the same n")

    @property
    def n(self) -> int:
        """Number of particles."""
        return self.position.shape[0]

    def copy(self) -> ParticleState:
        """Deep copy."""
        return ParticleState(
            self.position.copy(), self.velocity.copy(), self.angular_velocity.copy()
        )

    @classmethod
    def at_rest(cls, position: np.ndarray) -> ParticleState:
        """Particles at the given positions with v = Ω = 0."""
        x = np.asarray(position, dtype=np.float64)
        return cls(x.copy(), np.zeros_like(x), np.zeros_like(x))


def random_positions(
    n: int,
    radius: float,
    box: float,
    seed: int,
    *,
    gap: float = 0.0,
    max_rounds: int = 1000,
) -> np.ndarray:
    """n uniform random positions in [0, L)³ with no two centres closer than 2r_p + gap.

    Draw all positions, then redraw one member of every too-close pair (periodic minimum
    image) until none remain; seeded with ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    n : number of particles; radius : r_p [L0]; box : L [L0]; seed : RNG seed;
    gap : extra surface clearance [L0] ≥ 0; max_rounds : bound on the redraw rounds.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    r = positive("radius", radius)
    box = positive("box", box)
    gap = non_negative("gap", gap)
    dmin = 2.0 * r + gap
    phi = n * (4.0 / 3.0) * np.pi * (0.5 * dmin) ** 3 / box**3
    if phi > 0.3:
        raise ValueError(f"excluded volume fraction {phi:.3g} too high for random placement")
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, box, (int(n), 3))
    for _ in range(int(max_rounds)):
        pairs = cKDTree(x, boxsize=box).query_pairs(dmin, output_type="ndarray")
        if pairs.size == 0:
            return x
        redo = np.unique(pairs[:, 1])
        x[redo] = rng.uniform(0.0, box, (redo.size, 3))
    raise ValueError("could not place the particles without overlap; lower n or radius")


@dataclass
class PairTable:
    """Neighbour pairs of the current fluid step and their contact histories.

    Attributes
    ----------
    i, j : int64 (m,), i < j, sorted by the key i·n + j
    contact : int8 (m,), 1 while the pair is in contact (JKR state machine)
    hist : float64 (m, :data:`HIST_SIZE`), columns ``H_*``
    n : number of particles
    """

    i: np.ndarray
    j: np.ndarray
    contact: np.ndarray
    hist: np.ndarray
    n: int

    @classmethod
    def empty(cls, i: np.ndarray, j: np.ndarray, n: int) -> PairTable:
        """A table of the given pairs, none in contact."""
        m = len(i)
        hist = np.zeros((m, HIST_SIZE))
        hist[:, H_EVENT] = -1.0
        return cls(
            np.ascontiguousarray(i, dtype=np.int64),
            np.ascontiguousarray(j, dtype=np.int64),
            np.zeros(m, dtype=np.int8),
            hist,
            int(n),
        )

    @property
    def keys(self) -> np.ndarray:
        """Sort keys i·n + j."""
        return pair_keys(self.i, self.j, self.n)

    def in_contact(self) -> tuple[np.ndarray, np.ndarray]:
        """(i, j) of the pairs in contact."""
        c = self.contact != 0
        return self.i[c], self.j[c]

    def rebuild(self, i: np.ndarray, j: np.ndarray) -> PairTable:
        """A table of the new pairs (i, j), sorted, with the histories of pairs in contact
        carried over. Every pair in contact must be in the new list (the search radius exceeds
        the contact distance); otherwise ``RuntimeError``."""
        new = PairTable.empty(i, j, self.n)
        c = np.nonzero(self.contact)[0]
        if c.size:
            old_keys = self.keys[c]
            new_keys = new.keys
            pos = np.searchsorted(new_keys, old_keys)
            ok = (pos < new_keys.size) & (new_keys[np.minimum(pos, new_keys.size - 1)] == old_keys)
            if not np.all(ok):
                raise RuntimeError(
                    f"{int((~ok).sum())} pair(s) in contact are missing from the new "
                    "neighbour list; increase the search radius"
                )
            new.contact[pos] = self.contact[c]
            new.hist[pos] = self.hist[c]
        return new
