"""Diagnostics: Table I self-consistency, spectrum sums, ε two ways, initial field."""

import math

import numpy as np
import pytest

from dnsdem.initial import model_spectrum, random_solenoidal
from dnsdem.navier_stokes import FluidConfig
from dnsdem.statistics import (
    STAT_FIELDS,
    TABLE_I,
    FlowStatistics,
    TimeAverage,
    as_row,
    energy_spectrum,
    flow_statistics,
)
from dnsdem.timestepping import FluidSolver


def test_table_i_self_consistency():
    """Table I: q = 1.5·0.28², ε = 0.0105, ν = 0.001 give η, τ_k, λ, Re_λ, T_e."""
    st = FlowStatistics.from_budget(q=1.5 * 0.28**2, eps=0.0105, nu=0.001, kmax=128 / 3)
    assert st.u_rms == pytest.approx(0.28, rel=1e-12)
    assert st.eta == pytest.approx(0.01757, abs=5e-6)
    assert st.tau_k == pytest.approx(0.3086, abs=5e-5)
    assert st.lambda_ == pytest.approx(0.3347, abs=5e-5)
    assert st.Re_lambda == pytest.approx(93.7, abs=0.05)
    assert st.T_e == pytest.approx(7.47, abs=0.005)
    assert st.kmax_eta == pytest.approx(0.75, abs=0.005)
    assert TABLE_I["Re_lambda"] == 93.0


def test_random_field_spectrum_and_eps_two_ways(wisdom_dir):
    cfg = FluidConfig(N=24, nu=0.01, forcing=None, q_init=0.2, k_peak=3.0, seed=5)
    s = FluidSolver(cfg, planner_effort="FFTW_ESTIMATE", wisdom_dir=wisdom_dir)
    s.initialize_random()
    k, E = energy_spectrum(s.grid, s.uh)
    assert E.sum() == pytest.approx(0.2, rel=1e-12)
    shape = model_spectrum(k, 3.0)
    filled = E > 0
    ratio = E[filled] / shape[filled]
    assert np.allclose(ratio, ratio[0], rtol=1e-10)  # shell-by-shell rescaling to E0
    st = flow_statistics(s)
    assert st.eps_vorticity == pytest.approx(st.eps, rel=1e-12)
    assert st.q == pytest.approx(0.2, rel=1e-12)
    u = s.velocity()
    assert 0.5 * np.mean(np.sum(u * u, axis=0)) == pytest.approx(0.2, rel=1e-12)
    assert st.cfl == pytest.approx(np.abs(u).sum(axis=0).max() * cfg.dt / (2 * math.pi / 24))
    assert abs(st.skewness) < 0.3  # a Gaussian field has zero skewness up to sampling


def test_random_field_is_seeded(plan16, grid16):
    a = random_solenoidal(plan16, grid16, 0.1, 2.5, seed=1)
    b = random_solenoidal(plan16, grid16, 0.1, 2.5, seed=1)
    c = random_solenoidal(plan16, grid16, 0.1, 2.5, seed=2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.all(a[:, 0, 0, 0] == 0)


def test_time_average():
    rows = np.array(
        [as_row(FlowStatistics.from_budget(0.1176, e, 0.001, 42.0, time=t))
         for t, e in ((1.0, 0.010), (2.0, 0.011))]
    )  # fmt: skip
    avg = TimeAverage.from_samples(rows)
    assert avg.n_samples == 2 and avg.t_start == 1.0 and avg.t_end == 2.0
    assert avg.mean["eps"] == pytest.approx(0.0105) and avg.std["eps"] == pytest.approx(5e-4)
    assert avg.deviation_from_table_i()["eps"] == pytest.approx(0.0, abs=1e-12)
    assert len(STAT_FIELDS) == rows.shape[1]
    with pytest.raises(ValueError, match="samples"):
        TimeAverage.from_samples(np.zeros((0, 3)))
