"""The a-priori breakage law: P_b = 1 − v_c/v from isotropic impact directions, and β over the
gamma law of impact speeds against quadrature."""

import numpy as np
import pytest
from scipy import integrate, stats

from smolagg.breakage import breakage_efficiency, breakage_probability


def test_breaking_probability_is_that_of_isotropic_impact_directions():
    """A hit at speed v breaks the bond iff its component along the bond, v·|cos θ|, exceeds
    v_c; for isotropic directions |cos θ| is uniform, so P = 1 − v_c/v (Monte Carlo)."""
    rng = np.random.default_rng(4)
    n = rng.normal(size=(200_000, 3))
    cos = np.abs(n[:, 2] / np.linalg.norm(n, axis=1))
    for v in (0.5, 1.0, 1.5, 3.0, 10.0):
        mc = float(np.mean(v * cos > 1.0))
        assert float(breakage_probability(v, 1.0)) == pytest.approx(mc, abs=4e-3)
    assert breakage_probability([0.0, 0.99, 2.0], 1.0).tolist() == [0.0, 0.0, 0.5]


@pytest.mark.parametrize("shape", [0.7, 1.515, 3.0])
@pytest.mark.parametrize(("v_c", "mean"), [(0.5, 2.0), (3.3, 2.0), (12.0, 2.0)])
def test_efficiency_over_the_gamma_law_against_quadrature(shape, v_c, mean):
    law = stats.gamma(shape, scale=mean / shape)
    want = integrate.quad(lambda v: (1 - v_c / v) * law.pdf(v), v_c, np.inf, limit=200)[0]
    got = breakage_efficiency(v_c, mean, gamma_shape=shape)
    assert got == pytest.approx(want, rel=1e-8, abs=1e-12)  # the tail cancels to ~1e-14
    assert breakage_efficiency(v_c, mean, distribution="delta") == max(0.0, 1 - v_c / mean)


def test_bad_breakage_law_input():
    for kwargs, match in (
        ({"critical_velocity": 0.0, "mean_speed": 1.0}, "critical_velocity"),
        ({"critical_velocity": 1.0, "mean_speed": -1.0}, "mean_speed"),
        ({"critical_velocity": 1.0, "mean_speed": 1.0, "distribution": "x"}, "distribution"),
        ({"critical_velocity": 1.0, "mean_speed": 1.0, "gamma_shape": 0.0}, "gamma_shape"),
    ):
        with pytest.raises(ValueError, match=match):
            breakage_efficiency(**kwargs)
    with pytest.raises(ValueError, match="speed"):
        breakage_probability([-1.0], 1.0)
