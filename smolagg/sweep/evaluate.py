"""Evaluate design points: put a point's values into the base inputs, run the lean design
call (:func:`smolagg.design.design_point`, the numbers of the full design call without its
tables and plots) and reduce its result to one row of outputs. A batch of points is one task
of the executor."""

from __future__ import annotations

import contextlib
import logging
import math
import os
import socket
import time
import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd

from smolagg.design import DesignInputs, DesignPoint, design_point
from smolagg.sweep.parameters import apply_parameters
from smolagg.sweep.spec import SCALAR_QUANTITIES, OutputSpec, output_column
from smolagg.validity import ModelErrorEstimate

#: The validated model error of a point (:func:`smolagg.validity.model_error`): the relative
#: errors measured against the DNS-DEM at the nearest validated run (NaN when the point is
#: extrapolated or Θ is given), "validated", "extrapolated" or "none" (Θ given, or the point
#: failed), and the run the errors come from or the ranges the point leaves.
MODEL_ERROR_COLUMNS = (
    "model_error_kappa",
    "model_error_kappa_m0",
    "model_error_agglomerated",
    "model_validity",
    "model_error_basis",
)
#: Columns every row carries besides the inputs, outputs and model error.
STATUS_COLUMNS = ("regime", "solver_error", "run_time", "status", "message", "worker")


def result_outputs(result: DesignPoint, outputs: OutputSpec) -> dict[str, float]:
    """The wanted outputs of one design call (time-dependent ones at ``outputs.times``), from
    a lean :class:`~smolagg.design.DesignPoint` or a full :class:`~smolagg.design.DesignResult`
    alike (the same numbers)."""
    row: dict[str, float] = {}
    scene = result.inputs.scene
    scalars = {
        "theta": result.theta,
        "adhesion_normal": result.adhesion_normal,
        "mean_normal_velocity": result.mean_normal_velocity,
        "stokes": scene.stokes,
        "adhesion": scene.adhesion,
        "loss_time": result.pbe.loss_time,
    }
    for q in outputs.quantities:
        if q in SCALAR_QUANTITIES:
            v = scalars[q]
            row[output_column(q, None)] = np.nan if v is None else float(v)
    columns = result.columns
    t = np.asarray(columns["t_s"])
    for time_s in outputs.times:
        k = int(np.argmin(np.abs(t - time_s)))
        if abs(t[k] - time_s) > 1e-9 * time_s:
            raise RuntimeError(f"output time {time_s:g} s is not in the design call's times")
        for q in outputs.quantities:
            if q not in SCALAR_QUANTITIES:
                row[output_column(q, time_s)] = float(np.asarray(columns[q])[k])
    return row


def model_error_row(estimate: ModelErrorEstimate | None) -> dict[str, object]:
    """The :data:`MODEL_ERROR_COLUMNS` of a point from its validated model error."""
    if estimate is None:
        values: tuple[object, ...] = (math.nan, math.nan, math.nan, "none", "Θ given")
    elif estimate.inside:
        values = (
            estimate.kappa_error,
            estimate.kappa_m0_error,
            estimate.agglomerated_error,
            "validated",
            estimate.basis,
        )
    else:
        values = (math.nan, math.nan, math.nan, "extrapolated", "; ".join(estimate.reasons))
    return dict(zip(MODEL_ERROR_COLUMNS, values, strict=True))


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@contextlib.contextmanager
def _collected_logs():
    """Gather the package's log warnings of one point instead of printing one per point."""
    logger = logging.getLogger("smolagg")
    handler, propagate = _Collect(), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield handler.messages
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


def evaluate_point(
    base: DesignInputs, outputs: OutputSpec, values: dict[str, float]
) -> dict[str, object]:
    """One design point: its outputs and status. A point whose inputs are invalid or whose
    solve fails is kept with status ``failed``, NaN outputs and the error in ``message``."""
    start = time.perf_counter()
    row: dict[str, object] = dict.fromkeys(outputs.columns, np.nan)
    row.update(dict.fromkeys(MODEL_ERROR_COLUMNS[:3], np.nan))
    row.update(model_validity="none", model_error_basis="")
    row.update(regime="", solver_error=np.nan, status="ok", message="")
    with warnings.catch_warnings(record=True) as caught, _collected_logs() as logged:
        warnings.simplefilter("always")
        try:
            result = design_point(apply_parameters(base, values))
            row.update(result_outputs(result, outputs))
            row.update(model_error_row(result.model_error))
            row["regime"] = result.regime
            row["solver_error"] = float(result.pbe.error_estimate)
            notes = [*result.warnings, *result.caveats]
        except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError) as exc:
            row["status"] = "failed"
            notes = [f"{type(exc).__name__}: {exc}"]
    for text in logged + [str(w.message) for w in caught]:
        if text not in notes:
            notes.append(text)
    row["message"] = " | ".join(" ".join(n.split()) for n in notes)
    row["run_time"] = time.perf_counter() - start
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def evaluate_batch(
    base: DesignInputs,
    outputs: OutputSpec,
    names: Sequence[str],
    point_ids: Sequence[int],
    values: np.ndarray,
) -> pd.DataFrame:
    """Evaluate the points ``point_ids`` with parameter ``values`` (n, len(names)); one row
    each, with the columns of :func:`row_columns`."""
    values = np.asarray(values, dtype=float).reshape(len(point_ids), len(names))
    rows = []
    for pid, vals in zip(point_ids, values, strict=True):
        point = dict(zip(names, vals.tolist(), strict=True))
        rows.append({"point_id": int(pid), **point, **evaluate_point(base, outputs, point)})
    frame = pd.DataFrame(rows, columns=row_columns(names, outputs))
    floats = [*outputs.columns, *MODEL_ERROR_COLUMNS[:3]]
    return frame.astype({"point_id": "int64", **dict.fromkeys(floats, "float64")})


def row_columns(names: Sequence[str], outputs: OutputSpec) -> list[str]:
    """The columns of a sweep's rows, in dataset order."""
    return ["point_id", *names, *outputs.columns, *MODEL_ERROR_COLUMNS, *STATUS_COLUMNS]
