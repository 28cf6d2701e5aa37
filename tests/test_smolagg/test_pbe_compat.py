"""The former module paths re-export the objects of the smolagg.pbe package."""

import importlib

import pytest

import smolagg.pbe as pbe

FORMER = {
    "smolagg.solvers": ["solve_pbe", "METHODS", "PBEResult", "CVODESolver", "DEFAULT_ATOL"],
    "smolagg.fastpbe": ["solve_fast", "low_rank_kernel", "FastPBESystem", "NewtonSolver"],
    "smolagg.sectional": ["solve_sectional", "geometric_grid", "golovin_solution"],
    "smolagg._pbe_kernels": ["coagulation_gain", "drop_rhs", "lower_solve_block"],
}


@pytest.mark.parametrize("module", sorted(FORMER))
def test_former_modules_re_export_the_package_objects(module: str) -> None:
    mod = importlib.import_module(module)
    assert mod.__doc__ and "re-export" in mod.__doc__
    for name in FORMER[module]:
        assert name in mod.__all__
        obj = getattr(mod, name)
        home = importlib.import_module(obj.__module__) if hasattr(obj, "__module__") else None
        assert home is None or home.__name__.startswith("smolagg.pbe")


def test_package_namespace_is_complete() -> None:
    for name in pbe.__all__:
        assert getattr(pbe, name) is not None
    for name in ("PBESystem", "GelationWarning", "constant_kernel_solution", "solve_pbe"):
        assert name in pbe.__all__
    # every public module lists its names
    for sub in ("system", "discrete", "sectional", "grids", "lowrank", "newton", "solvers",
                "cvode", "base", "result", "analytic"):  # fmt: skip
        mod = importlib.import_module(f"smolagg.pbe.{sub}")
        assert all(hasattr(mod, name) for name in mod.__all__)


def test_one_registry_names_every_method() -> None:
    from smolagg.pbe.lowrank import INTEGRATORS

    assert set(INTEGRATORS) <= set(pbe.METHODS)
    assert {"cvode", "cvode-krylov", "cvode-adams", "bdf", "radau", "lsoda", "bdf-fd"} <= set(
        pbe.METHODS
    )
