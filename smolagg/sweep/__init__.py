"""Design sweeps: many design calls over a grid or a quasi-random sample of uncertain inputs,
run serially or on Dask, streamed to a parquet dataset that a rerun resumes, then summarised
by output quantiles and Sobol sensitivity indices (see ``docs/sweep.md``).

Modules: :mod:`~smolagg.sweep.parameters` (names, distributions), :mod:`~smolagg.sweep.spec`
(the sweep file and the design matrix), :mod:`~smolagg.sweep.evaluate` (one batch of design
calls), :mod:`~smolagg.sweep.store` (the dataset on disk), :mod:`~smolagg.sweep.engine`
(serial and Dask execution), :mod:`~smolagg.sweep.analysis` (quantiles, Sobol indices),
:mod:`~smolagg.sweep.report` (plots, Markdown summary), :mod:`~smolagg.sweep.cli`.
"""

from smolagg.sweep.engine import SweepRun, run_sweep
from smolagg.sweep.parameters import Parameter, apply_parameters
from smolagg.sweep.spec import OutputSpec, SweepSpec
from smolagg.sweep.store import SweepStore, read_results

__all__ = [
    "OutputSpec",
    "Parameter",
    "SweepRun",
    "SweepSpec",
    "SweepStore",
    "apply_parameters",
    "read_results",
    "run_sweep",
]
