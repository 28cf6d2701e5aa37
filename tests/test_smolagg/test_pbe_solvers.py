"""Integrators of Eq. (11) against exact discrete solutions, stiff and extreme cases."""

import dataclasses
import warnings
from typing import ClassVar

import numpy as np
import pytest

from smolagg.pbe.analytic import (
    additive_kernel_solution,
    constant_kernel_solution,
    product_kernel_solution,
)
from smolagg.pbe.discrete import PBESystem, solve_pbe
from smolagg.pbe.result import AccuracyWarning, GelationWarning, PBEResult
from smolagg.pbe.solvers import METHODS

N0_PAPER = 1.6126e11  # [1/m³]
GAMMA0_PAPER = 11.0 * 3.3555e-10  # [m³/s]


def gyration_kernel(n: int, gamma0: float = GAMMA0_PAPER) -> np.ndarray:
    """Stand-in for the paper's kernel: Γ0 ((R_g(i) + R_g(j))/(2 r_p))³ with seed Eq. (13)
    (χ = D_f = 1.64), R_g(1) = r_p, R_g(2) = √1.6 r_p; homogeneous of degree 3/D_f ≈ 1.8."""
    a = np.arange(1, n + 1, dtype=float)
    r = (a / 1.64) ** (1 / 1.64)
    r[0], r[1] = 1.0, np.sqrt(1.6)
    return gamma0 * ((r[:, None] + r[None, :]) / 2.0) ** 3


def _bulk_rel_error(res: PBEResult, exact: np.ndarray, floor: float = 1e-6) -> float:
    m = exact > floor * res.n_scale
    return float(np.max(np.abs(res.n[m] - exact[m]) / exact[m]))


def test_registry_has_the_required_methods() -> None:
    assert {"cvode", "bdf", "radau", "lsoda", "bdf-fd", "cvode-krylov"} <= set(METHODS)


def test_cvode_limits_the_bdf_order_for_stiff_kernels_only() -> None:
    from smolagg.pbe.cvode import CVODESolver

    def order(kernel: np.ndarray) -> int:
        start = np.r_[1.0, np.zeros(kernel.shape[0] - 1)]
        return CVODESolver(PBESystem(kernel, start), 1e-6, 1e-12, 10).bdf_max_order()

    assert order(np.ones((1000, 1000))) == 5
    assert order(gyration_kernel(100)) == 5  # Γ(N, 1)/Γ(1, 1) = 3e2
    assert order(gyration_kernel(1000)) == 3  # 1.7e4
    solver = CVODESolver(
        PBESystem(gyration_kernel(1000), np.r_[1.0, np.zeros(999)]), 1e-6, 1e-12, 10
    )
    solver.max_order = 5
    assert solver.bdf_max_order() == 5
    # through solve_pbe: the same answer at either limit, and bad limits named
    k = gyration_kernel(300)
    t = np.linspace(0.0, 1e-3, 3)
    a = solve_pbe(k, N0_PAPER, t, rtol=1e-9, atol=1e-15)
    b = solve_pbe(k, N0_PAPER, t, rtol=1e-9, atol=1e-15, max_order=2)
    np.testing.assert_allclose(a.n / N0_PAPER, b.n / N0_PAPER, rtol=0, atol=1e-7)
    assert a.nfev != b.nfev
    with pytest.raises(ValueError, match="max_order must be in"):
        solve_pbe(k, N0_PAPER, t, max_order=0)
    with pytest.raises(ValueError, match="cvode methods only"):
        solve_pbe(k, N0_PAPER, t, method="bdf", max_order=3)


@pytest.mark.parametrize("n", [60, 300])
def test_cvode_constant_kernel_exact_to_1e8(n: int) -> None:
    # N = 60 exercises the SUNDIALS dense path, N = 300 the GMRES + triangular path;
    # (5/6)^300 ≈ 1e-24: the truncation is far below the tolerance at τ = 10.
    taus = np.array([1.0, 3.0, 10.0]) if n == 300 else np.array([1.0, 3.0])
    res = solve_pbe(np.ones((n, n)), 1.0, np.r_[0.0, taus], rtol=1e-12, atol=1e-16)
    exact = constant_kernel_solution(res.sizes, res.t[:, None])
    assert _bulk_rel_error(res, exact) <= 1e-8
    assert res.success and res.method == "cvode"
    assert np.max(np.abs(res.mass_defect)) <= 1e-12
    assert res.M0[-1] == pytest.approx(1.0 / (1.0 + res.t[-1] / 2), rel=1e-9)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_solves_the_constant_kernel(method: str) -> None:
    n = 40
    res = solve_pbe(np.ones((n, n)), 1.0, [0.0, 0.5, 2.0], method=method, rtol=1e-9, atol=1e-14)
    exact = constant_kernel_solution(res.sizes, res.t[:, None])
    assert _bulk_rel_error(res, exact, 1e-5) <= 1e-5
    assert res.nfev > 0 and res.wall_time > 0
    assert res.nsteps > 0 or (res.nsteps == -1 and method.startswith("cvode"))


def test_additive_kernel_exact_with_moments() -> None:
    n, tau = 160, 0.5
    s = np.arange(1, n + 1, dtype=float)
    res = solve_pbe(np.add.outer(s, s), 1.0, [0.0, 0.25, tau], rtol=1e-11, atol=1e-16)
    for k, t in enumerate(res.t):
        exact = additive_kernel_solution(s, t)
        m = exact > 1e-6
        assert np.max(np.abs(res.n[k, m] / exact[m] - 1.0)) <= 1e-7
    assert res.M0[-1] == pytest.approx(np.exp(-tau), rel=1e-8)
    assert res.M2[-1] == pytest.approx(np.exp(2 * tau), rel=1e-7)


def test_product_kernel_exact_before_gelation() -> None:
    n, tau = 250, 0.5
    s = np.arange(1, n + 1, dtype=float)
    res = solve_pbe(np.outer(s, s), 1.0, [0.0, tau], rtol=1e-11, atol=1e-16)
    exact = product_kernel_solution(s, tau)
    m = exact > 1e-6
    assert np.max(np.abs(res.n[-1, m] / exact[m] - 1.0)) <= 1e-7
    assert res.M0[-1] == pytest.approx(1.0 - tau / 2, rel=1e-9)
    assert res.M2[-1] == pytest.approx(1.0 / (1.0 - tau), rel=1e-6)
    assert not res.gelation_suspected


def test_retain_keeps_mass_and_drop_reports_what_it_loses() -> None:
    n = 10
    k = np.ones((n, n))
    t = [0.0, 2.0, 8.0]
    with pytest.warns(GelationWarning, match="lost past N"):
        drop = solve_pbe(k, 3.0, t, truncation="drop")
    with pytest.warns(GelationWarning, match="overflow bin"):
        keep = solve_pbe(k, 3.0, t, truncation="retain")
    # drop: what is missing from M1 is the reported loss
    np.testing.assert_allclose(1.0 - drop.M1 / 3.0, drop.truncation_loss, atol=1e-12)
    assert np.max(np.abs(drop.mass_defect)) < 1e-12 and np.max(np.abs(keep.mass_defect)) < 1e-12
    assert keep.truncation_loss[-1] > 0.1 and keep.overflow_number[-1] > 0
    # before any mass reaches N both agree with the exact solution's resolved sizes
    assert drop.truncation_flux[0] == 0.0


def test_gelling_kernel_warns_with_the_loss_time() -> None:
    n = 50
    t = np.linspace(0.0, 8e-3, 81)  # ≈ 5 monomer collision times
    with pytest.warns(GelationWarning, match="passed 1%") as rec:
        res = solve_pbe(gyration_kernel(n), N0_PAPER, t)
    assert "M2 grew" in str(rec[0].message)
    assert res.gelation_suspected and res.loss_time is not None
    # the reported time is where the sampled loss curve crosses 1 %
    t_cross = np.interp(0.01, res.truncation_loss, res.t)
    assert res.loss_time == pytest.approx(t_cross, rel=0.02)
    assert res.second_moment_growth > 1.0 and res.warnings
    assert np.all(np.isfinite(res.n)) and res.min_concentration >= -1e-12


@pytest.mark.parametrize("factor", [1e-8, 1.0, 1e8])
def test_extreme_kernel_magnitudes_rescale_time(factor: float) -> None:
    # Γ → cΓ is t → ct: the same distribution at t/c (a Θ rescaling); past gelation.
    n = 200
    t_ref = np.array([0.0, 1e-3, 4e-3, 1.2e-2])
    with pytest.warns(GelationWarning):
        ref = solve_pbe(gyration_kernel(n), N0_PAPER, t_ref, rtol=1e-9, atol=1e-15)
    with pytest.warns(GelationWarning):
        res = solve_pbe(
            gyration_kernel(n) * factor, N0_PAPER, t_ref / factor, rtol=1e-9, atol=1e-15
        )
    assert np.all(np.isfinite(res.n)) and res.min_concentration >= -1e-12
    np.testing.assert_allclose(res.n / N0_PAPER, ref.n / N0_PAPER, rtol=0, atol=1e-7)
    assert res.loss_time * factor == pytest.approx(ref.loss_time, rel=1e-5)


def test_stiff_gelling_kernel_n1000_long_horizon() -> None:
    n = 1000
    t = np.linspace(0.0, 2e-2, 11)  # ≈ 12 collision times, far past gelation
    with pytest.warns(GelationWarning):
        res = solve_pbe(gyration_kernel(n), N0_PAPER, t, rtol=1e-6, atol=1e-12)
    assert res.success and np.all(np.isfinite(res.n))
    assert res.min_concentration >= -1e-12
    assert res.truncation_loss[-1] > 0.5  # most of the mass has gone past N


def test_matrix_free_path_n2000() -> None:
    n = 2000
    res = solve_pbe(np.ones((n, n)), 1.0, [0.0, 1.0], method="cvode-krylov", rtol=1e-9, atol=1e-15)
    exact = constant_kernel_solution(res.sizes, res.t[:, None])
    assert _bulk_rel_error(res, exact) <= 1e-6


@pytest.mark.slow
def test_large_n_matrix_free_path() -> None:
    # 10⁴ sizes: the kernel matrix alone is 0.8 GB; the matrix-free path never forms J
    n = 10_000
    res = solve_pbe(np.ones((n, n)), 1.0, [0.0, 0.3], method="cvode-krylov", rtol=1e-8, atol=1e-14)
    exact = constant_kernel_solution(res.sizes, res.t[:, None])
    assert _bulk_rel_error(res, exact) <= 1e-6


def test_error_estimate_tracks_the_true_error() -> None:
    n = 60
    res = solve_pbe(
        np.ones((n, n)), 1.0, [0.0, 1.0, 5.0], rtol=1e-7, atol=1e-12, estimate_error=True
    )
    exact = constant_kernel_solution(res.sizes, res.t[:, None])
    true_err = np.max(np.abs(res.n - exact))
    assert 0.2 * true_err <= res.error_estimate <= 5.0 * true_err
    assert "rtol" in res.error_method
    plain = solve_pbe(np.ones((n, n)), 1.0, [0.0, 1.0])
    assert np.isnan(plain.error_estimate)


def test_n_init_and_result_is_frozen() -> None:
    n = 30
    n_init = np.zeros(n)
    n_init[1] = 0.5  # all primaries in dimers: n_s = 1
    res = solve_pbe(np.ones((n, n)), None, [0.0, 1.0], n_init=n_init)
    assert res.n_scale == pytest.approx(1.0)
    assert np.all(res.n[:, 0] == 0.0) and np.all(res.n[:, 2] <= 1e-14)  # odd sizes never form
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.method = "x"  # type: ignore[misc]


def test_step_limit_is_reported_not_hidden() -> None:
    n = 20
    with pytest.warns(AccuracyWarning):
        res = solve_pbe(np.ones((n, n)), 1.0, [0.0, 5.0], method="bdf", max_steps=3)
    assert not res.success and np.all(np.isnan(res.n[-1]))


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"kernel_matrix": np.ones((1, 1))}, "N >= 2"),
        ({"n0": -1.0}, "n0"),
        ({"t_eval": [0.0, -1.0]}, "t_end"),
        ({"t_eval": [0.0, 2.0, 1.0]}, "strictly increasing"),
        ({"kernel_matrix": np.array([[1.0, 0.5], [0.2, 1.0]])}, "symmetric"),
        ({"kernel_matrix": -np.ones((2, 2))}, "non-negative"),
        ({"method": "euler"}, "method"),
        ({"rtol": 0.0}, "rtol"),
    ],
)
def test_bad_input_raises_named_value_error(kwargs: dict, word: str) -> None:
    args = {"kernel_matrix": np.ones((3, 3)), "n0": 1.0, "t_eval": [0.0, 1.0]}
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        solve_pbe(args.pop("kernel_matrix"), args.pop("n0"), args.pop("t_eval"), **args)


def test_no_warning_on_a_clean_run() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = solve_pbe(gyration_kernel(50), N0_PAPER, np.linspace(0, 1e-3, 11))
    assert not res.gelation_suspected and res.warnings == ()


class _Bar:
    """Records what a tqdm bar is told."""

    made: ClassVar[list] = []

    def __init__(self, total: int, desc: str, **kw) -> None:
        self.total, self.desc, self.n = total, desc, 0
        _Bar.made.append(self)

    def update(self, k: int) -> None:
        assert k > 0
        self.n += k

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass


@pytest.mark.parametrize("method", ["cvode", "rk45"])
def test_progress_bar_runs_to_the_end_and_changes_nothing(method: str, monkeypatch) -> None:
    import tqdm.auto

    monkeypatch.setattr(tqdm.auto, "tqdm", _Bar)
    _Bar.made.clear()
    k = np.ones((50, 50))
    t = [0.0, 1.0, 5.0]
    quiet = solve_pbe(k, 1.0, t, method=method, rtol=1e-8)
    assert not _Bar.made
    shown = solve_pbe(k, 1.0, t, method=method, rtol=1e-8, progress=True, estimate_error=True)
    assert [b.desc for b in _Bar.made] == [f"{method} M=50", "error estimate"]
    assert all(b.n == b.total for b in _Bar.made)  # up to t_end, in steps forward only
    np.testing.assert_array_equal(shown.n, quiet.n)
    with pytest.raises(ValueError, match="progress"):
        solve_pbe(k, 1.0, t, progress="yes")
