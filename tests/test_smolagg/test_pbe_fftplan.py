"""FFTW plans and wisdom shared by the low-rank population balance and the DNS."""

import numpy as np
import pytest

from smolagg import fftplan


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SMOLAGG_CACHE", str(tmp_path))
    return tmp_path


@pytest.mark.parametrize("effort", ["FFTW_ESTIMATE", "FFTW_MEASURE"])
def test_plan_gives_linear_convolutions(cache, effort: str) -> None:
    rng = np.random.default_rng(4)
    n, rank = 37, 3
    plan = fftplan.RealConvolutionPlan(n, rank, planner_effort=effort)
    w = rng.random((rank, n))
    spec = plan.forward(w)
    for r in range(rank):
        conv = plan.inverse(spec[r] * spec[r])
        np.testing.assert_allclose(conv, np.convolve(w[r], w[r])[:n], rtol=1e-12, atol=1e-13)
    # the plan's buffers are reused: a second call sees only its own input
    np.testing.assert_allclose(plan.forward(2 * w), 2 * spec, rtol=1e-13, atol=1e-13)
    assert plan.backend == "pyfftw" and effort in plan.describe()


def test_measured_plans_are_stored_and_found_again(cache) -> None:
    path = fftplan.default_wisdom_path()
    assert path.parent == cache
    fftplan.RealConvolutionPlan(1000 + 3, 2, planner_effort="FFTW_MEASURE")  # a new size
    assert path.stat().st_size > 0
    assert fftplan.load_wisdom(path, force=True)
    assert not fftplan.load_wisdom(path)  # once per process unless forced


def test_dnsdem_plans_use_the_same_wisdom_file(cache) -> None:
    from dnsdem.fft import make_plan

    plan = make_plan(8, 1, "pyfftw", planner_effort="FFTW_ESTIMATE")
    assert plan.wisdom_path == fftplan.default_wisdom_path()
    own = make_plan(8, 1, "pyfftw", planner_effort="FFTW_ESTIMATE", wisdom_dir=cache / "x")
    assert own.wisdom_path == cache / "x" / fftplan.WISDOM_FILE


def test_bad_plan_input_is_named(cache) -> None:
    with pytest.raises(ValueError, match="planner_effort"):
        fftplan.RealConvolutionPlan(8, 1, planner_effort="FFTW_FAST")
    with pytest.raises(ValueError, match="n, rank and threads"):
        fftplan.RealConvolutionPlan(0, 1)


def test_auto_takes_measured_plans_from_the_wisdom_only(cache) -> None:
    n = 777  # a length no other test plans
    assert fftplan.RealConvolutionPlan(n, 2).planner_effort == "FFTW_ESTIMATE"  # short, no wisdom
    fftplan.RealConvolutionPlan(n, 2, planner_effort="FFTW_MEASURE")
    plan = fftplan.RealConvolutionPlan(n, 2)
    assert plan.planner_effort == "FFTW_MEASURE (wisdom)"
    w = np.random.default_rng(1).random((2, n))
    conv = plan.inverse(plan.forward(w)[1] ** 2)
    np.testing.assert_allclose(conv, np.convolve(w[1], w[1])[:n], rtol=1e-12, atol=1e-12)
