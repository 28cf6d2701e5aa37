"""Reproduction cases, one module per claim of the seed paper (or of the validation itself).

Each module has a frozen ``Settings`` dataclass (with ``fast`` for the test suite), ``TITLE``
and ``run(settings) -> CaseResult``.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import ModuleType

#: Report order: the fluid, the paper's figures, then the model-error analyses.
ORDER = (
    "table1_fluid",
    "sec3a_kernel_ratio",
    "fig2_kernel",
    "fig3_stokes",
    "fig4_collapse",
    "fig5a_kappa",
    "fig6_theta",
    "sec3e_collision_velocity",
    "headon_sticking",
    "kernel_ingredients",
    "tracer_limit",
    "kernel_by_size",
    "kernel_transient",
    "breakage",
    "rigid_vs_jkr",
    "ablation",
    "seed_spread",
    "error_vs_runtime",
)


def case_names() -> list[str]:
    """The case modules, in report order (any not in ``ORDER`` last, sorted)."""
    found = {m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")}
    return [n for n in ORDER if n in found] + sorted(found - set(ORDER))


def load_case(name: str) -> ModuleType:
    return importlib.import_module(f"{__name__}.{name}")
