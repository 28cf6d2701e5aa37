"""FFT plans: round trips on odd and even sizes for every backend, normalisation, layout."""

import numpy as np
import pytest

from dnsdem.fft import BACKENDS, make_plan


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("N", [15, 16])
def test_round_trip(backend, N, wisdom_dir, rng):
    plan = make_plan(N, 1, backend, planner_effort="FFTW_ESTIMATE", wisdom_dir=wisdom_dir)
    u = rng.standard_normal((3, N, N, N))
    uh = plan.forward(u)
    assert uh.shape == (3, N, N, N // 2 + 1)
    ref = np.fft.rfftn(u, axes=(1, 2, 3)) / N**3
    assert np.max(np.abs(uh - ref)) < 1e-15 * np.max(np.abs(ref)) * N
    back = plan.backward(uh)
    assert np.max(np.abs(back - u)) < 1e-13
    # backward() keeps its input
    assert np.array_equal(uh, plan.forward(u))


@pytest.mark.parametrize("backend", BACKENDS)
def test_six_component_backward(backend, wisdom_dir, rng):
    N = 12
    plan = make_plan(N, 1, backend, planner_effort="FFTW_ESTIMATE", wisdom_dir=wisdom_dir)
    u = rng.standard_normal((6, N, N, N))
    uh = np.fft.rfftn(u, axes=(1, 2, 3)) / N**3
    out = plan.empty_real(6)
    plan.backward_destroy(uh.copy(), out)
    assert np.max(np.abs(out - u)) < 1e-13


@pytest.mark.parametrize("backend", BACKENDS)
def test_parseval_and_single_mode(backend, wisdom_dir):
    N = 16
    plan = make_plan(N, 1, backend, planner_effort="FFTW_ESTIMATE", wisdom_dir=wisdom_dir)
    x, y, z = plan.local_coordinates()
    u = plan.empty_real(3)
    u[0] = np.cos(2 * x[:, None, None] + 3 * z[None, None, :]) + 0 * y[None, :, None]
    u[1] = 0.0
    u[2] = 0.0
    uh = plan.forward(u)
    # cos(θ) = (e^{iθ} + e^{−iθ})/2: coefficient 1/2 at k = (2, 0, 3) (the rfft half)
    assert abs(uh[0, 2, 0, 3] - 0.5) < 1e-15
    w = plan.rfft_weights()[None, None, :]
    energy = 0.5 * np.sum(w * np.abs(uh[0]) ** 2)
    assert abs(energy - 0.5 * np.mean(u[0] ** 2)) < 1e-15


def test_bad_input(wisdom_dir):
    with pytest.raises(ValueError, match="backend"):
        make_plan(16, 1, "cufft")
    with pytest.raises(ValueError, match="N must"):
        make_plan(2, 1, "numpy")
    with pytest.raises(ValueError, match="threads"):
        make_plan(16, 0, "numpy")


def test_wisdom_is_stored(tmp_path):
    make_plan(10, 1, "pyfftw", planner_effort="FFTW_MEASURE", wisdom_dir=tmp_path)
    assert (tmp_path / "fftw-wisdom.pkl").stat().st_size > 0
