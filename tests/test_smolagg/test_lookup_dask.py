"""A kernel table built as Dask tasks (one St_k row per task) on a local cluster of two worker
processes equals the table built in this process, value for value.

Marked ``slow`` (a cluster of two processes: 20–60 s on 2 cores); run with
``pytest -m slow tests/test_smolagg/test_lookup_dask.py``.
"""

import numpy as np
import pytest

from smolagg.lookup import KernelTable


@pytest.mark.slow
def test_table_rows_as_dask_tasks_equal_the_serial_build(tmp_path):
    grid = {"sizes": 8, "stokes": [0.5, 2.0, 8.0], "re_lambda": [60.0, 120.0]}
    here = KernelTable.build(**grid, check_error=False)
    there = KernelTable.build(**grid, check_error=False, workers=2)
    np.testing.assert_array_equal(here.log_ratio, there.log_ratio)
    assert there.log_ratio.shape == (8, 8, 3, 2)
