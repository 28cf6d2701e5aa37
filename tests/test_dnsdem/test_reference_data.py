"""The committed 128³ Table I statistics (dnsdem/data): consistent record, and its claims."""

import json
from importlib import resources

import pytest

from dnsdem.navier_stokes import FluidConfig
from dnsdem.statistics import STAT_FIELDS, TABLE_I, FlowStatistics

KEYS = ("u_rms", "eps", "Re_lambda", "eta", "tau_k")


@pytest.fixture(scope="module")
def record():
    text = resources.files("dnsdem").joinpath("data/table1_N128.json").read_text()
    return json.loads(text)


def test_record_is_complete_and_consistent(record):
    cfg = FluidConfig.from_dict(record["config"])
    assert cfg.N == 128 and cfg.nu == 0.001 and cfg.dt == 0.005 and cfg.forcing is not None
    assert set(record["mean"]) == set(STAT_FIELDS) == set(record["std"])
    assert record["n_samples"] >= 50
    # the averaging window covers at least 2 large-eddy turnover times of Table I (T_e = 7.4),
    # sampled every 20 steps from step 5020 to step 8000
    assert record["t_end"] - record["t_start"] >= 2.0 * TABLE_I["T_e"]
    m = record["mean"]
    for k in KEYS:
        assert record["relative_deviation"][k] == pytest.approx(m[k] / TABLE_I[k] - 1.0)
    # derived scales of the mean budget agree with the mean of the instantaneous ones
    st = FlowStatistics.from_budget(m["q"], m["eps"], cfg.nu, 128 / 3)
    assert st.eta == pytest.approx(m["eta"], rel=0.01)
    assert m["eps_vorticity"] == pytest.approx(m["eps"], rel=1e-9)


def test_record_matches_table_i_within_5_percent(record):
    """u′, ε, Re_λ, η, τ_k within 5 % of Table I, with the default forcing target."""
    for k in KEYS:
        assert abs(record["relative_deviation"][k]) < 0.05, k
    assert FluidConfig.from_dict(record["config"]) == FluidConfig()
