"""Cell-list pair search and particle state against brute force."""

import math

import numpy as np
import pytest

from dnsdem.dem import neighbors, state

BOX = 2.0 * math.pi


def _as_set(i, j):
    return set(zip(i.tolist(), j.tolist(), strict=True))


@pytest.mark.numba
@pytest.mark.parametrize(
    ("n", "cutoff", "box"),
    # the last case is dense: more pairs than the first key buffer holds (it is regrown)
    [(400, 0.35, BOX), (300, 0.9, BOX), (60, 0.2, 1.0), (150, 2.0, BOX)],
)
def test_pair_list_matches_brute_force(n, cutoff, box, rng):
    x = rng.uniform(0.0, box, (n, 3))
    x[:5] = [
        [0.0, 0.0, 0.0],
        [box - 1e-3, 0.0, 0.0],
        [0.0, box - 1e-3, box - 1e-3],
        [0.5 * box, 0.5 * box, 0.0],
        [0.5 * box, 0.5 * box, box - 1e-9],
    ]
    i, j = neighbors.pair_list(x, box, cutoff)
    bi, bj = neighbors.brute_force_pairs(x, box, cutoff)
    assert _as_set(i, j) == _as_set(bi, bj)
    assert len(i) == len(bi) and np.all(i < j)
    keys = neighbors.pair_keys(i, j, n)
    assert np.all(np.diff(keys) > 0)  # sorted, no duplicates
    # positions outside [0, L) give the same pairs
    i2, j2 = neighbors.pair_list(x + box * rng.integers(-2, 3, x.shape), box, cutoff)
    assert _as_set(i2, j2) == _as_set(bi, bj)
    # with a small cap the all-pairs fallback gives the same result
    i3, j3 = neighbors.pair_list(x, box, cutoff, max_cells=2)
    assert _as_set(i3, j3) == _as_set(bi, bj)


def test_pair_list_validates():
    with pytest.raises(ValueError, match="cutoff"):
        neighbors.pair_list(np.zeros((2, 3)), 1.0, 0.6)
    with pytest.raises(ValueError, match="positions"):
        neighbors.pair_list(np.zeros((2, 2)), 1.0, 0.1)


def test_random_positions_seeded_and_non_overlapping():
    x = state.random_positions(2000, 0.05, 2.0, seed=3)
    assert x.shape == (2000, 3) and np.all((x >= 0) & (x < 2.0))
    bi, _ = neighbors.brute_force_pairs(x, 2.0, 0.1)
    assert bi.size == 0
    assert np.array_equal(x, state.random_positions(2000, 0.05, 2.0, seed=3))
    assert not np.array_equal(x, state.random_positions(2000, 0.05, 2.0, seed=4))
    with pytest.raises(ValueError, match="too high"):
        state.random_positions(10000, 0.1, 1.0, seed=0)


def test_minimum_image():
    d = np.array([0.1, 0.6, -0.6, 1.4, -2.45])
    m = state.minimum_image(d, 1.0)
    assert np.allclose(m, [0.1, -0.4, 0.4, 0.4, -0.45], atol=1e-15)
    assert abs(neighbors.minimum_image(0.6, 1.0) + 0.4) < 1e-15


def test_pair_table_carries_contact_histories():
    n = 10
    t = state.PairTable.empty(np.array([0, 1, 2]), np.array([5, 3, 4]), n)
    t.contact[1] = 1
    t.hist[1, state.H_XI_S] = 0.25
    t.hist[1, state.H_EVENT] = 7
    new = t.rebuild(np.array([0, 1, 1, 6]), np.array([9, 2, 3, 7]))
    k = int(np.nonzero(new.contact)[0][0])
    assert (new.i[k], new.j[k]) == (1, 3)
    assert new.hist[k, state.H_XI_S] == 0.25 and new.hist[k, state.H_EVENT] == 7
    assert new.contact.sum() == 1 and np.all(new.hist[new.contact == 0, state.H_EVENT] == -1)
    with pytest.raises(RuntimeError, match="missing"):
        t.rebuild(np.array([0]), np.array([5]))


def test_particle_state_validates_and_copies():
    s = state.ParticleState.at_rest(np.ones((4, 3)))
    c = s.copy()
    c.position[0, 0] = 5.0
    assert s.position[0, 0] == 1.0 and s.n == 4
    with pytest.raises(ValueError, match="velocity"):
        state.ParticleState(np.zeros((2, 3)), np.zeros((3, 3)), np.zeros((2, 3)))
