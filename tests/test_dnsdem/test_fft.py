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
    pyfftw = pytest.importorskip("pyfftw")
    # wisdom for this size held in memory from an earlier plan (of this process, or loaded from
    # a shared wisdom file) would leave nothing new to store
    pyfftw.forget_wisdom()
    make_plan(10, 1, "pyfftw", planner_effort="FFTW_MEASURE", wisdom_dir=tmp_path)
    assert (tmp_path / "fftw-wisdom.pkl").stat().st_size > 0


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("N", "threads"), [(15, 1), (16, 1), (16, 2), (24, 2)])
def test_band_limited_transforms_equal_the_full_ones(backend, N, threads, wisdom_dir, rng):
    from dnsdem.grid import SpectralGrid

    plan = make_plan(N, threads, backend, planner_effort="FFTW_ESTIMATE", wisdom_dir=wisdom_dir)
    band = SpectralGrid.from_plan(plan).band
    kx, ky, kz = plan.local_wavenumbers()
    in_box = (np.abs(ky)[:, None] <= band) & (kz[None, :] <= band)  # (k_y, k_z)
    box = (np.abs(kx)[:, None, None] <= band) & in_box[None]
    # backward: a band-limited 6-component spectrum of a real field
    spec = np.fft.rfftn(rng.standard_normal((6, N, N, N)), axes=(1, 2, 3)) * box
    uh = plan.buffer_spectral(6)
    uh[...] = spec
    out = plan.empty_real(6)
    plan.backward_band(uh, out, band)
    full = np.fft.irfftn(spec, s=(N, N, N), axes=(1, 2, 3)) * N**3
    assert np.max(np.abs(out - full)) < 1e-14 * np.max(np.abs(full))
    if backend == "pyfftw":  # the pruned plans never write the slab above the band
        assert not np.any(uh[..., band + 1 :])
    # forward: valid wherever |k_y|, k_z <= band (all k_x)
    u = rng.standard_normal((3, N, N, N))
    kept = u.copy()
    res = plan.forward_band(u, plan.empty_spectral(3), band)
    ref = np.fft.rfftn(u, axes=(1, 2, 3))
    assert np.max(np.abs((res - ref)[:, :, in_box])) < 1e-14 * np.max(np.abs(ref))
    assert np.array_equal(u, kept)


def test_band_outside_the_prunable_range_falls_back_to_full(wisdom_dir, rng):
    N = 8
    plan = make_plan(N, 1, "pyfftw", planner_effort="FFTW_ESTIMATE", wisdom_dir=wisdom_dir)
    u = rng.standard_normal((6, N, N, N))
    out = plan.empty_real(6)
    plan.backward_band(np.fft.rfftn(u, axes=(1, 2, 3)) / N**3, out, N // 2)
    assert np.max(np.abs(out - u)) < 1e-13
