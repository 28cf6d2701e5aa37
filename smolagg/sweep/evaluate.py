"""Evaluate design points: put a point's values into the base inputs, run the design call and
reduce its result to one row of outputs. A batch of points is one task of the executor."""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import time
import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd

from smolagg.design import DesignInputs, DesignResult, design_call
from smolagg.sweep.parameters import apply_parameters
from smolagg.sweep.spec import SCALAR_QUANTITIES, OutputSpec, output_column

#: Columns every row carries besides the inputs and outputs.
STATUS_COLUMNS = ("regime", "solver_error", "run_time", "status", "message", "worker")


def result_outputs(result: DesignResult, outputs: OutputSpec) -> dict[str, float]:
    """The wanted outputs of one design call (time-dependent ones at ``outputs.times``)."""
    row: dict[str, float] = {}
    scene = result.inputs.scene
    scalars = {
        "theta": result.theta,
        "adhesion_normal": result.adhesion_normal,
        "mean_normal_velocity": result.mean_normal_velocity,
        "stokes": scene.stokes,
        "adhesion": scene.adhesion,
    }
    for q in outputs.quantities:
        if q in SCALAR_QUANTITIES:
            v = scalars[q]
            row[output_column(q, None)] = np.nan if v is None else float(v)
    ts = result.timeseries
    t = ts["t_s"].to_numpy()
    for time_s in outputs.times:
        k = int(np.argmin(np.abs(t - time_s)))
        if abs(t[k] - time_s) > 1e-9 * time_s:
            raise RuntimeError(f"output time {time_s:g} s is not in the design call's times")
        for q in outputs.quantities:
            if q not in SCALAR_QUANTITIES:
                row[output_column(q, time_s)] = float(ts[q].iloc[k])
    return row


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
    row.update(regime="", solver_error=np.nan, status="ok", message="")
    with warnings.catch_warnings(record=True) as caught, _collected_logs() as logged:
        warnings.simplefilter("always")
        try:
            result = design_call(apply_parameters(base, values))
            row.update(result_outputs(result, outputs))
            row["regime"] = result.regime
            row["solver_error"] = float(result.pbe.error_estimate)
            notes = list(result.warnings)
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
    each: point_id, the inputs, the outputs, then ``STATUS_COLUMNS``."""
    values = np.asarray(values, dtype=float).reshape(len(point_ids), len(names))
    rows = []
    for pid, vals in zip(point_ids, values, strict=True):
        point = dict(zip(names, vals.tolist(), strict=True))
        rows.append({"point_id": int(pid), **point, **evaluate_point(base, outputs, point)})
    frame = pd.DataFrame(rows, columns=["point_id", *names, *outputs.columns, *STATUS_COLUMNS])
    return frame.astype({"point_id": "int64", **dict.fromkeys(outputs.columns, "float64")})
