"""Agglomerates (components, R_g across the periodic boundary) and collision counting."""

import math

import numpy as np
import pytest

from dnsdem.dem import agglomerates as ag
from dnsdem.dem import collisions as co
from dnsdem.dem.events import EventBatch

RP = 0.01
BOX = 1.0


def _brute_components(n, i, j):
    lab = list(range(n))
    changed = True
    while changed:
        changed = False
        for a, b in zip(i, j, strict=True):
            m = min(lab[a], lab[b])
            if lab[a] != m or lab[b] != m:
                lab[a] = lab[b] = m
                changed = True
    return np.array(lab)


def test_components_match_brute_force(rng):
    n = 200
    i = rng.integers(0, n, 150)
    j = rng.integers(0, n, 150)
    keep = i != j
    i, j = np.minimum(i, j)[keep], np.maximum(i, j)[keep]
    lab = ag.component_labels(n, i, j)
    ref = _brute_components(n, i.tolist(), j.tolist())
    # same partition: labels map one-to-one
    pairs = set(zip(lab.tolist(), ref.tolist(), strict=True))
    assert len(pairs) == len(set(lab.tolist())) == len(set(ref.tolist()))


def _chain(start, direction, count):
    step = 2 * RP * np.asarray(direction, float) / np.linalg.norm(direction)
    return np.array([np.asarray(start) + k * step for k in range(count)])


def test_gyration_radius_of_cluster_across_the_boundary():
    # a straight chain of 5 touching spheres (R_g² = (2r_p)²·2) crossing x = 0, plus a
    # triangle crossing a corner, a pair and a singlet
    chain = _chain([BOX - 0.03, 0.5, 0.5], [1, 0, 0], 5) % BOX
    tri = np.array([[0.0, 0.0, 0.0], [2 * RP, 0.0, 0.0], [RP, math.sqrt(3) * RP, 0.0]])
    tri = (tri - [0.005, 0.012, 0.0]) % BOX
    pair = np.array([[0.3, 0.3, 0.3], [0.32, 0.3, 0.3]])
    single = np.array([[0.7, 0.1, 0.6]])
    x = np.vstack([chain, tri, pair, single])
    i = np.array([0, 1, 2, 3, 5, 6, 5, 8])
    j = np.array([1, 2, 3, 4, 6, 7, 7, 9])
    snap = ag.snapshot(1.5, x, i, j, BOX, RP)
    order = np.argsort(snap.sizes)
    assert list(snap.sizes[order]) == [1, 2, 3, 5]
    rg = snap.gyration_radius[order]
    assert abs(rg[0] - RP) < 1e-15 and abs(rg[1] - math.sqrt(1.6) * RP) < 1e-15
    assert abs(rg[2] - 2 * RP / math.sqrt(3)) < 1e-12  # equilateral triangle of side 2r_p
    assert abs(rg[3] - math.sqrt(2.0) * 2 * RP) < 1e-12  # 5 points spaced 2r_p
    a, n_over_n0, p = snap.size_distribution()
    assert list(a) == [1, 2, 3, 5] and abs(p.sum() - 1.0) < 1e-15
    assert np.allclose(n_over_n0, 1.0 / 11.0, rtol=1e-15)  # one of each size, 11 primaries
    assert snap.largest == 5


def test_fractal_fit_recovers_constructed_power_law():
    chi, df = 1.64, 1.64
    sizes = np.repeat(np.arange(1, 13), 3)
    rg = np.where(sizes >= 3, RP * (sizes / chi) ** (1 / df), RP)
    snap = ag.AgglomerateSnapshot(0.0, int(sizes.sum()), 1.0, RP, sizes, rg)
    fit = snap.fractal_fit()
    assert abs(fit.chi - chi) < 1e-10 and abs(fit.fractal_dimension - df) < 1e-10
    assert (
        ag.AgglomerateSnapshot(0.0, 3, 1.0, RP, np.array([1, 2]), np.ones(2)).fractal_fit() is None
    )


def test_kappa_fit_of_constructed_exponential_distribution():
    kappa = 2.0
    a = np.arange(1, 15)
    beta = 2 * math.cosh(1 / kappa) - 2
    counts = np.round(1e6 * beta * np.exp(-a / kappa)).astype(int)  # n(A)/n0 · N, N ≈ 1e6
    sizes = np.repeat(a, counts)
    snap = ag.AgglomerateSnapshot(0.0, int((a * counts).sum()), 1.0, RP, sizes, np.ones(sizes.size))
    fit = snap.kappa_fit()
    assert abs(fit.kappa / kappa - 1) < 1e-3
    single = ag.AgglomerateSnapshot(0.0, 4, 1.0, RP, np.ones(4, int), np.ones(4))
    k1 = single.kappa_fit()
    assert k1 is None or k1.kappa < 0.2


def _batch(rows):
    t, i, j, k, v, ids = (np.array(c) for c in zip(*rows, strict=True))
    return EventBatch(t.astype(float), i, j, k, v.astype(float), ids)


def test_collision_counting_on_constructed_sequence():
    log = co.CollisionLog(n_particles=10, stick_time=0.01)
    nan = math.nan
    # step 1: 0–1 collide and stick; 2–3 collide and rebound quickly; 1–4 joins the doublet
    log.add(_batch([(0.001, 0, 1, 1, 0.2, 0), (0.002, 2, 3, 1, 0.3, 1),
                    (0.0021, 2, 3, 2, nan, 1), (0.003, 1, 4, 1, 0.1, 2)]),
            np.array([], int), np.array([], int))  # fmt: skip
    # step 2 (bonds 0–1, 1–4 active): 0–4 touch inside the triplet (a re-contact), 5–0 join
    log.add(_batch([(0.006, 0, 4, 1, 0.05, 3), (0.007, 0, 5, 1, 0.2, 4)]),
            np.array([0, 1]), np.array([1, 4]))  # fmt: skip
    df = log.table(t_end=0.1)
    assert list(df["event_id"]) == [0, 1, 2, 3, 4]
    assert list(df["size_i"]) == [1, 1, 2, 3, 3] and list(df["size_j"]) == [1, 1, 1, 3, 1]
    assert list(df["intra"]) == [False, False, False, True, False]
    assert list(df["stuck"]) == [True, False, True, True, True]
    assert abs(df["duration"][1] - 0.0001) < 1e-15
    s = log.summary(0.0, 0.01, volume=1.0, gamma0=1.0, surface_energy=1.0, density=2.0,
                    radius=0.5)  # fmt: skip
    assert s["collisions"] == 4 and s["intra_recontacts"] == 1
    assert abs(s["gamma"] - 2 * 4 / (0.01 * 1.0) / 10**2) < 1e-12
    assert abs(s["mean_v_cn"] - 0.2) < 1e-12 and s["sticking_fraction"] == 0.75
    assert abs(s["Ad_n"] - 1.0 / (2.0 * 0.04 * 0.5)) < 1e-12
    # a recent, unbroken contact is undecided at t_end
    assert log.table(t_end=0.012)["stuck"].isna().sum() == 3
    centres, gam = co.collision_kernel(df["time"], 10, 1.0, np.array([0.0, 0.005, 0.01]))
    assert np.allclose(gam, [2 * 3 / 0.005 / 100, 2 * 2 / 0.005 / 100]) and centres[0] == 0.0025


def test_saffman_turner_and_pair_statistics(rng):
    g0 = co.saffman_turner_kernel(0.0105, 0.001, 0.01)
    assert abs(g0 - 3.36e-5) < 0.01e-5  # Γ0 of the paper's Table I
    # uniform random points: g(R) ≈ 1; w_r of a rigid translation is 0
    n, box = 4000, 1.0
    x = rng.uniform(0, box, (n, 3))
    from dnsdem.dem.neighbors import pair_list

    i, j = pair_list(x, box, 0.05)
    st = co.contact_pair_statistics(x, np.ones((n, 3)), i, j, box, 0.02, shell=0.25)
    assert abs(st.radial_distribution - 1.0) < 4.0 / math.sqrt(st.n_pairs)
    assert st.mean_radial_speed == 0.0
    with pytest.raises(ValueError, match="dissipation_rate"):
        co.saffman_turner_kernel(0.0, 1e-3, 0.01)
