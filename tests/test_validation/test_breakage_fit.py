"""The breakage parameters measured in a collision log: which breaks a third particle caused,
the efficiency β per hit on an agglomerate and the spontaneous bond failure rate S."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from smolagg.units import PAPER_UNITS
from validation.breakage_fit import bond_time, fit_breakage, induced_mask


def _log(rows):
    cols = ["time", "i", "j", "size_i", "size_j", "intra", "stuck", "t_break"]
    c = pd.DataFrame(rows, columns=cols)
    c["v_cn"] = 0.2
    c["stuck"] = c["stuck"].astype("boolean")
    return c


def _sizes(rows):
    return pd.DataFrame(rows, columns=["time", "size", "count"])


LOG = _log(
    [
        (1.0, 0, 1, 1, 1, False, True, 3.0),  # broken at 3.0 ...
        (2.98, 2, 0, 1, 2, False, False, np.nan),  # ... just after particle 2 hit particle 0
        (1.0, 3, 4, 1, 1, False, True, 5.0),  # broken at 5.0, last third-party hit at 4.0
        (4.0, 3, 6, 2, 1, False, False, np.nan),
        (4.99, 3, 5, 2, 1, True, False, np.nan),  # a re-contact inside the agglomerate
        (4.995, 4, 3, 2, 2, False, False, np.nan),  # the bond's own partner: not a third
        (1.5, 7, 8, 1, 1, False, True, np.nan),  # never breaks
        (1.5, 9, 10, 1, 1, False, False, np.nan),  # rebound
    ]
)


def test_induced_breaks_need_a_third_particle_just_before():
    assert induced_mask(LOG).tolist() == [True, False]
    # a window wide enough to reach the hit at t = 4.0 makes both collision-induced
    assert induced_mask(LOG, window=1.5).tolist() == [True, True]


def test_efficiency_and_bond_rate():
    sizes = _sizes([(0.0, 1, 11), (2.0, 1, 5), (2.0, 2, 3), (4.0, 1, 7), (4.0, 2, 2)])
    run = SimpleNamespace(collisions=LOG, size_distribution=sizes)
    # bonds: 0 at t = 0, 3 at t = 2, 2 at t = 4 → ∫ = 3 + 5 = 8 bond·T0
    assert bond_time(run) == pytest.approx(8.0)
    fit = fit_breakage(run)
    assert fit.induced_breaks == 1 and fit.spontaneous_breaks == 1
    # hits on agglomerates (non-intra rows, one per partner of ≥ 2 primaries): 1 + 1 + 2 = 4
    assert fit.agglomerate_hits == 4
    assert fit.efficiency == pytest.approx(0.25)
    assert fit.bond_rate_T0 == pytest.approx(1.0 / 8.0)
    assert fit.induced_share == pytest.approx(0.5)


def test_breakage_term_from_the_fit_is_in_si():
    sizes = _sizes([(0.0, 1, 11), (2.0, 2, 3)])
    fit = fit_breakage(SimpleNamespace(collisions=LOG, size_distribution=sizes))
    b = fit.breakage(np.full((3, 3), 2.0))
    assert np.all(b.collision[0] == 0.0)
    assert b.collision[1, 2] == pytest.approx(2.0 * fit.efficiency)
    assert b.bond_rate == pytest.approx(fit.bond_rate_T0 / PAPER_UNITS.time)
